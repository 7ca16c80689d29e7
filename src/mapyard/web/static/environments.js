// The environments list (/): search, table, and the form for a new environment.
import { api, enc, h, metres, start, state } from "./common.js";

async function list() {
  const name = document.getElementById("filter-name").value.trim();
  const mapped = document.getElementById("filter-mapped").checked;
  const query = new URLSearchParams({ limit: "500" });
  if (name) query.set("name", name);
  if (mapped) query.set("has_map", "true");
  state("list-state", "Loading…");
  const page = await api(`/api/v1/environments?${query}`);
  const table = document.getElementById("environments");
  table.tBodies[0].replaceChildren(
    ...page.items.map((env) =>
      h(
        "tr",
        { dataset: { uid: env.uid } },
        h("th", { scope: "row" }, h("a", { href: `/environments/${enc(env.uid)}` }, env.name)),
        h("td", {}, h("code", {}, env.uid)),
        h("td", { class: "num" }, metres(env.floor, 2)),
        h("td", {}, env.latest_map_version ? `version ${env.latest_map_version}` : "none yet"),
        h("td", {}, env.description),
      ),
    ),
  );
  table.hidden = page.items.length === 0;
  const shown = page.items.length < page.total ? ` (${page.items.length} shown)` : "";
  state(
    "list-state",
    page.total ? `${page.total} environment${page.total === 1 ? "" : "s"}${shown}.` : "None yet.",
  );
}

async function create(event) {
  event.preventDefault();
  const value = (id) => document.getElementById(id).value.trim();
  const body = { name: value("env-name"), floor: Number(value("env-floor") || 0) };
  if (value("env-uid")) body.uid = value("env-uid");
  if (value("env-description")) body.description = value("env-description");
  state("create-state", "Creating…");
  try {
    const env = await api("/api/v1/environments", { method: "POST", json: body });
    state("create-state", `Created ${env.uid}. Opening it…`, "ok");
    location.assign(`/environments/${enc(env.uid)}`);
  } catch (err) {
    state("create-state", `Not created: ${err.message}`, "error");
  }
}

document.getElementById("filter-form").addEventListener("submit", (event) => {
  event.preventDefault();
  list().catch((err) => state("list-state", err.message, "error"));
});
document.getElementById("create-form").addEventListener("submit", create);
start(list, "list-state");
