// Request maps for a robot (/request?environment=…&robot=…&laser=…): pick or upload the robot,
// pick its laser, and see its localization and navigation maps side by side.
import { api, downloads, enc, facts, h, metres, start, state, uploadRobot } from "./common.js";
import { showMap } from "./viewer.js";

const params = new URLSearchParams(location.search);
const robots = new Map();
const envSelect = document.getElementById("env-select");
const robotSelect = document.getElementById("robot-select");
const laserSelect = document.getElementById("laser-select");

function options(select, items, wanted, empty) {
  select.replaceChildren(
    ...(items.length ? items : [{ value: "", label: empty }]).map((i) =>
      h("option", { value: i.value, selected: i.value === wanted }, i.label),
    ),
  );
}

function fillLasers(wanted) {
  const robot = robots.get(robotSelect.value);
  const lasers = robot ? robot.laser_links : [];
  const base = robot && robot.laser ? robot.laser.link : "";
  const items = lasers.map((l) => ({ value: l, label: l === base ? `${l} (base laser)` : l }));
  options(laserSelect, items, wanted || base, "(no laser link found: the robot's base laser)");
}

async function load() {
  const [envs, robotPage] = await Promise.all([
    api("/api/v1/environments?limit=500&has_map=true"),
    api("/api/v1/robots?limit=500"),
  ]);
  options(
    envSelect,
    envs.items.map((e) => ({ value: e.uid, label: `${e.name} (${e.uid})` })),
    params.get("environment"),
    "No environment has a 3D map yet",
  );
  for (const r of robotPage.items) robots.set(r.id, r);
  fillRobots(params.get("robot"));
  fillLasers(params.get("laser"));
}

function fillRobots(wanted) {
  options(
    robotSelect,
    [...robots.values()].map((r) => ({ value: r.id, label: `${r.name} (${r.id})` })),
    wanted,
    "No robot yet: upload one",
  );
}

async function waitForJobs(ids, limitMs = 120000) {
  const until = Date.now() + limitMs;
  let pending = [...ids];
  while (pending.length && Date.now() < until) {
    await new Promise((r) => setTimeout(r, 300));
    const jobs = await Promise.all(pending.map((id) => api(`/api/v1/jobs/${enc(id)}`)));
    const failed = jobs.find((j) => j.status === "failed");
    if (failed) throw new Error(`generation failed: ${failed.error}`);
    pending = pending.filter((_, i) => jobs[i].status === "running");
  }
  if (pending.length) throw new Error("the maps are still being made: try again shortly");
}

async function request(event) {
  event.preventDefault();
  const body = {
    environment: envSelect.value,
    robot: robotSelect.value,
    options: { clearance: Number(document.getElementById("clearance").value || 0.05) },
  };
  if (laserSelect.value) body.laser = laserSelect.value;
  const button = document.getElementById("request-button");
  button.disabled = true;
  state("request-state", "Asking for the maps…");
  const t0 = performance.now();
  try {
    let answer = await api("/api/v1/map-requests", {
      method: "POST",
      json: body,
      withStatus: true,
    });
    while (answer.status === 202) {
      state("request-state", "The maps are being made…");
      await waitForJobs(answer.doc.jobs.map((j) => j.id));
      answer = await api("/api/v1/map-requests", { method: "POST", json: body, withStatus: true });
    }
    const ms = performance.now() - t0;
    const query = new URLSearchParams({ environment: body.environment, robot: body.robot });
    if (body.laser) query.set("laser", body.laser);
    history.replaceState(null, "", `/request?${query}`);
    await render(answer.doc, ms);
  } catch (err) {
    state("request-state", `No maps: ${err.message}`, "error");
  } finally {
    button.disabled = false;
  }
}

async function render(doc, ms) {
  const entry = doc.results[0];
  if (entry.error) {
    state("request-state", `${entry.environment.name}: ${entry.error}`, "error");
    return;
  }
  const p = entry.parameters;
  const sources = new Set([entry.localization.source, entry.navigation.source]);
  const section = document.getElementById("answer");
  document.getElementById("answer-title").textContent =
    `Maps of ${entry.environment.name} for ${doc.robot.name}`;
  facts(document.getElementById("answer-facts"), [
    ["Robot", `${doc.robot.name} (${doc.robot.source})`],
    ["Laser", h("code", {}, p.laser), "answer-laser"],
    ["Laser height above the floor", metres(p.laser_height), "laser-height"],
    ["Localization slice (map frame)", `z = ${metres(p.slice_z)}`, "slice-z"],
    ["Navigation band (map frame)", `${metres(p.z_min)} to ${metres(p.z_max)}`, "band"],
    ["Robot's height band above the floor", `${metres(p.band_low)} to ${metres(p.band_high)}`],
    ["Floor · clearance", `${metres(p.floor)} · ${metres(p.clearance)}`],
    ["3D map", `version ${entry.map3d.version} (${entry.map3d.filename})`],
    ["Answered in", `${ms.toFixed(0)} ms (${[...sources].join(" and ")})`, "answer-time"],
  ]);
  section.hidden = false;
  document.getElementById("localization-height").textContent =
    `The slice at the laser's height, z = ${metres(p.slice_z)}.`;
  document.getElementById("navigation-height").textContent =
    `Everything from ${metres(p.z_min)} to ${metres(p.z_max)} projected down.`;
  const [loc, nav] = await Promise.all(
    ["localization", "navigation"].map((kind) => card(kind, entry[kind])),
  );
  follow(loc.map, nav.map);
  state("request-state", `Maps ready (${[...sources].join(" and ")}).`, "ok");
  section.scrollIntoView({ block: "start" });
}

async function card(kind, m) {
  const figure = document.getElementById(`card-${kind}`);
  const container = document.getElementById(`viewer-${kind}`);
  container.dataset.key = m.key;
  const viewer = await showMap(container, m, `${kind} map`);
  const c = m.counts || {};
  figure
    .querySelector("figcaption")
    .replaceChildren(
      `${viewer.width} × ${viewer.height} cells of ${viewer.meta.resolution} m; ` +
        `${c.occupied ?? "?"} occupied, ${c.free ?? "?"} free, ${c.unknown ?? "?"} unknown ` +
        `(${m.source === "generated" ? "made now" : "from the store"}). `,
      downloads(m.links),
    );
  return viewer;
}

/** Pan and zoom the two maps together (they share the map frame). */
function follow(a, b) {
  let busy = false;
  const sync = (from, to) => () => {
    if (busy) return;
    busy = true;
    to.setView(from.getCenter(), from.getZoom(), { animate: false });
    busy = false;
  };
  a.on("move zoomend", sync(a, b));
  b.on("move zoomend", sync(b, a));
}

async function upload(event) {
  event.preventDefault();
  const file = document.getElementById("robot-file").files[0];
  const id = document.getElementById("robot-id").value.trim();
  state("robot-state", `Uploading ${file.name}…`);
  try {
    const robot = await uploadRobot(file, id);
    robots.set(robot.id, robot);
    fillRobots(robot.id);
    fillLasers();
    state("robot-state", `Stored as ${robot.id}, and selected.`, "ok");
  } catch (err) {
    state("robot-state", `Not stored: ${err.message}`, "error");
  }
}

robotSelect.addEventListener("change", () => fillLasers());
document.getElementById("request-form").addEventListener("submit", request);
document.getElementById("robot-form").addEventListener("submit", upload);
start(load, "request-state");
