// A robot (/robots/{id}): downloads, laser pose, height band, footprint (drawn), and its links
// (read from its SRDL in the RDF store, as the API's robot answer does not list them).
import { api, band, enc, facts, h, local, metres, sparql, start, state, when } from "./common.js";

const id = document.getElementById("main").dataset.id;
const SVG = "http://www.w3.org/2000/svg";

function svg(tag, attrs = {}, ...children) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  for (const c of children) el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return el;
}

function pose(laser) {
  const xyz = laser.xyz.map((v) => v.toFixed(3)).join(", ");
  const rpy = laser.rpy.map((v) => v.toFixed(3)).join(", ");
  return `xyz (${xyz}) m, rpy (${rpy}) rad`;
}

function polygon(points) {
  const list = points.map(([x, y]) => `(${x.toFixed(3)}, ${y.toFixed(3)})`).join(" ");
  if (points.length <= 8) return list;
  return h("details", {}, h("summary", {}, `${points.length} vertices (x, y) m`), list);
}

function topView(robot) {
  const fp = robot.footprint;
  const laser = robot.laser;
  const points = fp ? fp.polygon : [];
  const reach = [
    fp ? fp.radius : 0.3,
    ...points.flat().map(Math.abs),
    ...(laser ? laser.xyz.slice(0, 2).map(Math.abs) : []),
  ];
  const r = Math.max(...reach) * 1.25;
  const font = r * 0.075;
  const root = svg("svg", {
    viewBox: `${-r} ${-r} ${2 * r} ${2 * r}`,
    role: "img",
    "aria-label": "Top view of the robot's footprint and laser",
    class: "robot-svg",
  });
  root.append(
    svg("line", { x1: 0, y1: 0, x2: r * 0.8, y2: 0, class: "axis-x" }),
    svg("line", { x1: 0, y1: 0, x2: 0, y2: -r * 0.8, class: "axis-y" }),
    svg("text", { x: r * 0.82, y: font * 0.4, "font-size": font }, "x"),
    svg("text", { x: font * 0.4, y: -r * 0.82, "font-size": font }, "y"),
  );
  if (fp) {
    root.append(
      svg("circle", { cx: 0, cy: 0, r: fp.radius, class: "radius" }),
      svg("polygon", {
        points: points.map(([x, y]) => `${x},${-y}`).join(" "),
        class: "footprint",
      }),
      svg("text", { x: -r * 0.95, y: r * 0.92, "font-size": font }, `radius ${metres(fp.radius)}`),
    );
  }
  if (laser) {
    const [x, y] = laser.xyz;
    const yaw = laser.rpy[2];
    const len = r * 0.25;
    root.append(
      svg("line", {
        x1: x,
        y1: -y,
        x2: x + len * Math.cos(yaw),
        y2: -(y + len * Math.sin(yaw)),
        class: "laser-ray",
      }),
      svg("circle", { cx: x, cy: -y, r: r * 0.03, class: "laser" }),
      svg("text", { x: x + font * 0.5, y: -y - font * 0.6, "font-size": font }, laser.link),
    );
  }
  return root;
}

function sideView(robot) {
  const b = robot.height_band;
  const laser = robot.laser;
  const [lo, hi] = b ? b.above_floor : [0, 0];
  const top = Math.max(hi, laser ? laser.height_above_floor : 0, 0.2) * 1.2;
  const xs = robot.footprint ? robot.footprint.polygon.map((p) => p[0]) : [-0.3, 0.3];
  const [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  const span = Math.max(x1 - x0, top * 0.5);
  const pad = span * 0.9;
  const font = top * 0.055;
  const root = svg("svg", {
    viewBox: `${x0 - pad} ${-top} ${x1 - x0 + 2 * pad} ${top + font * 2}`,
    role: "img",
    "aria-label": "Side view of the robot's height band and laser height",
    class: "robot-svg",
  });
  root.append(svg("line", { x1: x0 - pad, y1: 0, x2: x1 + pad, y2: 0, class: "floor" }));
  root.append(svg("text", { x: x0 - pad * 0.95, y: font * 1.4, "font-size": font }, "floor"));
  if (b) {
    root.append(
      svg("rect", { x: x0, y: -hi, width: x1 - x0, height: hi - lo, class: "band" }),
      svg("text", { x: x1 + font * 0.4, y: -hi + font, "font-size": font }, metres(hi, 2)),
      svg("text", { x: x1 + font * 0.4, y: -lo, "font-size": font }, metres(lo, 2)),
    );
  }
  if (laser) {
    const z = laser.height_above_floor;
    root.append(
      svg("line", { x1: x0 - pad * 0.6, y1: -z, x2: x1 + pad * 0.2, y2: -z, class: "laser-ray" }),
      svg("circle", { cx: laser.xyz[0], cy: -z, r: top * 0.015, class: "laser" }),
      svg(
        "text",
        { x: x0 - pad * 0.95, y: -z - font * 0.4, "font-size": font },
        `laser ${metres(z, 2)}`,
      ),
    );
  }
  return root;
}

async function links(robot) {
  const graph = `${document.body.dataset.graphBase}robots/${robot.id}`;
  state("links-state", "Reading the links from the SRDL…");
  const rows = await sparql(
    "PREFIX srdl: <http://ias.cs.tum.edu/kb/srdl2-comp.owl#>\n" +
      `SELECT DISTINCT ?name WHERE { GRAPH <${graph}> { ` +
      "?l a srdl:UrdfLink ; srdl:urdfName ?name } } " +
      "ORDER BY ?name",
  );
  const lasers = new Set(robot.laser_links);
  document
    .getElementById("links")
    .replaceChildren(
      ...rows.map((r) =>
        h(
          "li",
          { class: lasers.has(r.name) ? "laser-link" : "" },
          h("code", {}, r.name),
          lasers.has(r.name) ? " (laser)" : "",
        ),
      ),
    );
  state("links-state", `${rows.length} links; lasers marked.`);
}

async function load() {
  const robot = await api(`/api/v1/robots/${enc(id)}`);
  document.title = `${robot.name} · mapyard`;
  const title = document.getElementById("robot-title");
  title.replaceChildren(robot.name);
  if (robot.name !== robot.id) title.append(" ", h("code", {}, robot.id));
  facts(document.getElementById("robot-facts"), [
    ["Kind", robot.kind],
    ["Uploaded", when(robot.created_at)],
    ["IRI", h("code", {}, robot.iri)],
    [
      "Downloads",
      h(
        "span",
        { class: "downloads" },
        h("a", { href: local(robot.source), download: "" }, `source (${robot.kind})`),
        h("a", { href: local(robot.srdl), download: "" }, "SRDL (OWL)"),
      ),
    ],
  ]);
  document.getElementById("request-link").href = `/request?robot=${enc(robot.id)}`;
  const laser = robot.laser;
  facts(document.getElementById("laser-facts"), [
    ["Base laser", laser ? h("code", {}, laser.link) : "none found", "laser-link"],
    ["Pose (in the root frame)", laser ? pose(laser) : "—", "laser-pose"],
    ["Horizontal", laser ? (laser.horizontal ? "yes" : "no") : "—"],
    ["Height above the floor", laser ? metres(laser.height_above_floor) : "—", "laser-height"],
    ["Laser links", robot.laser_links.length ? robot.laser_links.join(", ") : "none"],
  ]);
  const fp = robot.footprint;
  facts(document.getElementById("band-facts"), [
    ["Height band (above the floor)", band(robot.height_band), "band"],
    ["Floor height (root frame)", metres(robot.floor_height)],
    ["Footprint radius", fp ? metres(fp.radius) : "—", "footprint-radius"],
    ["Footprint polygon", fp ? polygon(fp.polygon) : "—", "footprint-polygon"],
  ]);
  document.getElementById("top-view").replaceChildren(topView(robot));
  document.getElementById("side-view").replaceChildren(sideView(robot));
  const missing = robot.unresolved_meshes.length;
  document.getElementById("meshes-count").textContent =
    `${missing} unresolved mesh${missing === 1 ? "" : "es"}`;
  if (missing) {
    document
      .getElementById("meshes")
      .replaceChildren(
        ...robot.unresolved_meshes.map((m) => h("li", {}, h("code", {}, m.link), ": ", m.filename)),
      );
    document.getElementById("meshes-box").hidden = false;
  }
  document.getElementById("robot-body").hidden = false;
  state("robot-state", "");
  await links(robot).catch((err) => state("links-state", `Links not available: ${err.message}`));
}

start(load, "robot-state");
