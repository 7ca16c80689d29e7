// An environment (/environments/{uid}): its 3D map versions with statistics, a top-down preview
// (the projection of everything between floor and ceiling), its 2D maps in a viewer, downloads,
// and the upload of a new 3D map version.
//
// The API has no listing of an environment's 2D maps yet: they are found through SPARQL
// (knowrob:describedInMap, as the RDF store describes them) and read from /api/v1/maps2d/{key}.
import {
  api,
  bytes,
  downloads,
  enc,
  facts,
  h,
  local,
  metres,
  sparql,
  start,
  state,
  tidy,
  when,
} from "./common.js";
import { showMap } from "./viewer.js";

const uid = document.getElementById("main").dataset.id;
const CLEARANCE = 0.05;
const MAX_MAPS = 50;
const PREFIXES = `PREFIX knowrob: <http://ias.cs.tum.edu/kb/knowrob.owl#>
PREFIX roboearth: <http://www.roboearth.org/kb/roboearth.owl#>
`;
let env = null;
let previewKey = null;

function literal(text) {
  return `"${text.replace(/\\/g, "\\\\").replace(/"/g, '\\"')}"`;
}

function keyOf(iri) {
  return iri.split("/").pop();
}

async function load() {
  env = await api(`/api/v1/environments/${enc(uid)}`);
  document.title = `${env.name} · mapyard`;
  const title = document.getElementById("env-title");
  title.replaceChildren(env.name);
  if (env.name !== env.uid) title.append(" ", h("code", {}, env.uid));
  const semantic = env.semantic_description
    ? h("a", { href: local(env.semantic_description) }, "OWL (RDF/XML)")
    : "none";
  facts(document.getElementById("env-facts"), [
    ["Floor height", metres(env.floor), "env-floor"],
    ["Description", env.description || "—"],
    ["Created", when(env.created_at)],
    ["IRI", h("code", {}, env.iri)],
    ["Semantic description", semantic],
  ]);
  state("env-state", "");
  document.getElementById("request-link").href = `/request?environment=${enc(uid)}`;
  document.getElementById("env-actions").hidden = false;
  await loadVersions();
}

async function loadVersions() {
  const versions = (await api(`/api/v1/environments/${enc(uid)}/maps`)).items;
  versions.sort((a, b) => b.version - a.version);
  const table = document.getElementById("versions");
  table.tBodies[0].replaceChildren(...versions.map(versionRow));
  table.hidden = versions.length === 0;
  if (!versions.length) {
    state("versions-state", "No 3D map yet: upload one below.");
    document.getElementById("upload-box").open = true;
    state("maps-state", "No 2D maps without a 3D map.");
    return;
  }
  state("versions-state", `${versions.length} version${versions.length === 1 ? "" : "s"}.`);
  showStats(versions[0]);
  try {
    await preview(versions[0]);
  } catch (err) {
    document.getElementById("preview-caption").textContent = `No preview: ${err.message}`;
  }
  await loadMaps();
}

function versionRow(v) {
  const button = h(
    "button",
    { type: "button", class: "small", "aria-pressed": "false", onclick: () => showStats(v) },
    `Version ${v.version}`,
  );
  button.dataset.version = v.version;
  return h(
    "tr",
    { dataset: { version: v.version } },
    h("th", { scope: "row" }, String(v.version)),
    h("td", {}, when(v.created_at)),
    h("td", {}, v.filename),
    h("td", { class: "num" }, bytes(v.size)),
    h("td", { class: "num" }, metres(v.resolution)),
    h("td", {}, h("code", { title: v.sha256 }, `${v.sha256.slice(0, 12)}…`)),
    h("td", {}, button),
    h("td", {}, h("a", { href: local(v.download), download: "" }, `${uid}-v${v.version}`)),
  );
}

function point(xyz) {
  return xyz.map((x) => x.toFixed(2)).join(", ");
}

function showStats(v) {
  const s = v.statistics || {};
  for (const b of document.querySelectorAll("#versions button[aria-pressed]")) {
    b.setAttribute("aria-pressed", String(b.dataset.version === String(v.version)));
  }
  const box = (lo, hi) => (lo ? `(${point(lo)}) – (${point(hi)}) m` : "—");
  const extent = s.bbox_min
    ? s.bbox_max.map((hi, i) => (hi - s.bbox_min[i]).toFixed(2)).join(" × ") + " m"
    : "—";
  const histogram = Object.entries(s.depth_histogram || {})
    .map(([depth, count]) => `${depth}: ${count}`)
    .join(", ");
  document.getElementById("stats-title").textContent = `Statistics of version ${v.version}`;
  facts(document.getElementById("stats-facts"), [
    ["Tree type", s.tree_type],
    ["Resolution", metres(s.resolution)],
    ["Nodes", s.nodes, "stat-nodes"],
    ["Leaves", s.leaves, "stat-leaves"],
    ["Occupied leaves", s.occupied_leaves, "stat-occupied"],
    ["Free leaves", s.free_leaves],
    ["Bounding box", box(s.bbox_min, s.bbox_max)],
    ["Extent", extent],
    ["Floor", metres(s.floor)],
    ["Ceiling", metres(s.ceiling)],
    ["Leaves by depth", histogram || "—"],
  ]);
  document.getElementById("stats").hidden = false;
}

/** The band of the preview: from just above the floor to just below the ceiling, else all. */
function previewBand(s) {
  let zMin = s.floor !== null && s.floor !== undefined ? s.floor + CLEARANCE : s.bbox_min[2];
  let zMax =
    s.ceiling !== null && s.ceiling !== undefined ? s.ceiling - s.resolution / 2 : s.bbox_max[2];
  if (!(zMax > zMin)) [zMin, zMax] = [s.bbox_min[2], s.bbox_max[2]];
  return [Number(zMin.toFixed(4)), Number(zMax.toFixed(4))];
}

async function preview(version) {
  const s = version.statistics || {};
  const section = document.getElementById("preview-section");
  if (!s.bbox_min) {
    section.hidden = true;
    return;
  }
  section.hidden = false;
  const caption = document.getElementById("preview-caption");
  const [zMin, zMax] = previewBand(s);
  caption.textContent = `Projecting ${zMin}–${zMax} m…`;
  // RoboEarth's call makes (once) and stores the band's projection; its PNG is found by the PGM.
  const body = { env: uid, z_min: String(zMin), z_max: String(zMax) };
  const [answer] = await api("/api/service/3dto2dmap", { method: "POST", json: body });
  const pgm = answer["2dmap"].pgm;
  // Maps are content-addressed: another band may share this PGM, so match the heights too.
  const rows = await sparql(
    `${PREFIXES}PREFIX myr: <https://mapyard.dev/ns/map#>\n` +
      `SELECT ?g WHERE { ?g roboearth:linkToImageFile ${literal(pgm)} ; ` +
      "myr:zmin ?a ; myr:zmax ?b . " +
      `FILTER(abs(?a - ${zMin}) < 1e-6 && abs(?b - ${zMax}) < 1e-6) } LIMIT 1`,
  );
  if (!rows.length) throw new Error("the projection is not described in the RDF store");
  previewKey = keyOf(rows[0].g);
  const map2d = await api(`/api/v1/maps2d/${enc(previewKey)}`);
  const img = document.getElementById("preview-img");
  await new Promise((resolve, reject) => {
    img.onload = resolve;
    img.onerror = () => reject(new Error("the preview image did not load"));
    img.alt =
      `Top-down projection of ${env.name}, version ${version.version}: occupied cells black, ` +
      "free white, unknown grey";
    img.src = local(map2d.links.png);
  });
  const size = `${map2d.width} × ${map2d.height} cells of ${map2d.resolution} m`;
  caption.replaceChildren(
    `Everything between ${metres(zMin, 2)} and ${metres(zMax, 2)} seen from above ` +
      `(version ${version.version}, ${size}; black occupied, white free, grey unknown). `,
    downloads(map2d.links),
  );
  caption.dataset.zMin = zMin;
  caption.dataset.zMax = zMax;
}

function heights(m) {
  const p = m.params || {};
  if (m.kind === "localization") return `slice at z = ${metres(p.z)}`;
  return `band ${metres(p.z_min)} to ${metres(p.z_max)}`;
}

async function loadMaps() {
  state("maps-state", "Looking up the 2D maps…");
  const rows = await sparql(
    `${PREFIXES}SELECT ?g ?created WHERE { <${env.iri}> knowrob:describedInMap ?g . ` +
      "?g a roboearth:OccupancyGridMap ; roboearth:creationDateTime ?created } " +
      `ORDER BY DESC(?created) LIMIT ${MAX_MAPS}`,
  );
  const found = await Promise.all(
    rows.map((r) => api(`/api/v1/maps2d/${enc(keyOf(r.g))}`).catch(() => null)),
  );
  const maps = found.filter(Boolean);
  const table = document.getElementById("maps");
  table.tBodies[0].replaceChildren(...maps.map(mapRow));
  table.hidden = maps.length === 0;
  if (!maps.length) {
    state("maps-state", "No 2D maps yet: request maps for a robot.");
    return;
  }
  state("maps-state", `${maps.length} 2D map${maps.length === 1 ? "" : "s"}, newest first.`);
  const first = maps.find((m) => m.key !== previewKey) || maps[0];
  await show(first);
}

function mapRow(m) {
  const label = m.key === previewKey ? `${m.kind} (preview)` : m.kind;
  const [w, h_] = [m.width * m.resolution, m.height * m.resolution];
  const extent = `${w.toFixed(2)} × ${h_.toFixed(2)} m`;
  return h(
    "tr",
    { dataset: { key: m.key, kind: m.kind } },
    h("th", { scope: "row" }, label),
    h("td", {}, heights(m)),
    h("td", {}, `version ${m.map_version}`),
    h("td", { class: "num" }, `${m.width} × ${m.height} cells (${extent})`),
    h("td", {}, when(m.created_at)),
    h(
      "td",
      {},
      h(
        "button",
        { type: "button", class: "small", "aria-pressed": "false", onclick: () => show(m) },
        "Show",
      ),
    ),
    h("td", {}, downloads(m.links)),
  );
}

async function show(m) {
  for (const row of document.querySelectorAll("#maps tbody tr")) {
    row.querySelector("button").setAttribute("aria-pressed", String(row.dataset.key === m.key));
  }
  const box = document.getElementById("viewer-box");
  box.hidden = false;
  const container = document.getElementById("viewer");
  container.dataset.key = m.key;
  const viewer = await showMap(container, m, `${m.kind} map`);
  document
    .getElementById("viewer-caption")
    .replaceChildren(
      `${m.kind[0].toUpperCase()}${m.kind.slice(1)} map, ${heights(m)}, from 3D map version ` +
        `${m.map_version}: ${viewer.width} × ${viewer.height} cells of ` +
        `${viewer.meta.resolution} m, origin (${tidy(viewer.meta.origin[0])}, ` +
        `${tidy(viewer.meta.origin[1])}) m. The pointer's ` +
        "position is" +
        " shown in map-frame metres. ",
      downloads(m.links),
    );
}

async function waitForJobs(ids, limitMs = 120000) {
  const until = Date.now() + limitMs;
  let pending = [...ids];
  while (pending.length && Date.now() < until) {
    await new Promise((r) => setTimeout(r, 500));
    const jobs = await Promise.all(pending.map((id) => api(`/api/v1/jobs/${enc(id)}`)));
    pending = pending.filter((_, i) => jobs[i].status === "running");
  }
  return pending.length === 0;
}

async function upload(event) {
  event.preventDefault();
  const file = document.getElementById("map-file").files[0];
  if (!file) return;
  state("upload-state", `Uploading ${file.name} (${bytes(file.size)})…`);
  try {
    const version = await api(`/api/v1/environments/${enc(uid)}/maps?filename=${enc(file.name)}`, {
      method: "POST",
      body: file,
      headers: { "Content-Type": "application/octet-stream" },
    });
    const jobs = version.regeneration_jobs || [];
    state(
      "upload-state",
      `Stored as version ${version.version}` +
        (jobs.length ? `; making again the ${jobs.length} map set(s) asked for before…` : "."),
      "ok",
    );
    await loadVersions();
    if (jobs.length && (await waitForJobs(jobs))) {
      state("upload-state", `Stored as version ${version.version}; its maps are made.`, "ok");
      await loadMaps();
    }
  } catch (err) {
    state("upload-state", `Not stored: ${err.message}`, "error");
  }
}

document.getElementById("upload-form").addEventListener("submit", upload);
start(load, "env-state");
