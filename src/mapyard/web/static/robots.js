// The robots list (/robots) and the robot upload form.
import { api, band, enc, h, metres, start, state, uploadRobot } from "./common.js";

async function list() {
  const page = await api("/api/v1/robots?limit=500");
  const table = document.getElementById("robots");
  table.tBodies[0].replaceChildren(
    ...page.items.map((r) =>
      h(
        "tr",
        { dataset: { id: r.id } },
        h("th", { scope: "row" }, h("a", { href: `/robots/${enc(r.id)}` }, r.id)),
        h("td", {}, r.name),
        h("td", {}, r.kind),
        h("td", {}, r.laser ? h("code", {}, r.laser.link) : "none found"),
        h("td", { class: "num" }, r.laser ? metres(r.laser.height_above_floor) : "—"),
        h("td", {}, band(r.height_band)),
        h("td", {}, h("a", { href: `/request?robot=${enc(r.id)}` }, "Request maps")),
      ),
    ),
  );
  table.hidden = page.items.length === 0;
  state(
    "list-state",
    page.total ? `${page.total} robot${page.total === 1 ? "" : "s"}.` : "None yet.",
  );
}

async function upload(event) {
  event.preventDefault();
  const file = document.getElementById("robot-file").files[0];
  const meshes = document.getElementById("robot-meshes").files[0] || null;
  const id = document.getElementById("robot-id").value.trim();
  state("robot-state", `Uploading ${file.name}…`);
  try {
    const robot = await uploadRobot(file, id, meshes);
    state("robot-state", `Stored as ${robot.id}. Opening it…`, "ok");
    location.assign(`/robots/${enc(robot.id)}`);
  } catch (err) {
    state("robot-state", `Not stored: ${err.message}`, "error");
  }
}

document.getElementById("robot-form").addEventListener("submit", upload);
start(list, "list-state");
