// Shared by every page: the API key field, calls to the JSON API, DOM building, formatting.
//
// The key is kept in localStorage and sent as `Authorization: Bearer <key>`, as the API expects.
// Download links in the API's answers are absolute (the service's public URL); pages use their
// path on this origin, since the same app serves them (and so `fetch` stays same-origin).

const KEY = "mapyard.apiKey";

export function apiKey() {
  try {
    return localStorage.getItem(KEY) || "";
  } catch {
    return "";
  }
}

function setKey(value) {
  if (value) localStorage.setItem(KEY, value);
  else localStorage.removeItem(KEY);
}

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

function detailText(doc, fallback) {
  const detail = doc && (doc.detail ?? doc.error?.message ?? doc.message);
  if (Array.isArray(detail)) {
    return detail.map((d) => `${(d.loc || []).slice(1).join(".") || "body"}: ${d.msg}`).join("; ");
  }
  return typeof detail === "string" ? detail : fallback;
}

/** Call the API: JSON in (``json``) or a raw ``body``; JSON out (``null`` for 204), or text
 * (``text``), or ``{status, doc}`` (``withStatus``). Errors throw :class:`ApiError`. */
export async function api(path, options = {}) {
  const { method = "GET", json, headers = {}, text = false, withStatus = false } = options;
  let { body } = options;
  const h = new Headers(headers);
  const key = apiKey();
  if (key) h.set("Authorization", `Bearer ${key}`);
  if (json !== undefined) {
    h.set("Content-Type", "application/json");
    body = JSON.stringify(json);
  }
  const response = await fetch(path, { method, headers: h, body });
  if (!response.ok) {
    let doc = null;
    try {
      doc = await response.json();
    } catch {
      /* not JSON */
    }
    const message = detailText(doc, `${response.status} ${response.statusText}`);
    if (response.status === 401) askForKey(message);
    else if (response.status === 403) notice(`Your API key may not do this: ${message}`);
    throw new ApiError(response.status, message);
  }
  if (response.status === 204) return null;
  const result = text ? await response.text() : await response.json();
  return withStatus ? { status: response.status, doc: result } : result;
}

/** A SPARQL SELECT's rows, as objects of plain values. */
export async function sparql(query) {
  const doc = await api("/api/v1/sparql", { method: "POST", json: { query } });
  return doc.results.bindings.map((row) =>
    Object.fromEntries(Object.entries(row).map(([k, v]) => [k, v.value])),
  );
}

/** The path of a download link on this origin (links name the service's public URL). */
export function local(url) {
  const u = new URL(url, location.href);
  return u.pathname.startsWith("/blobs/") ? u.pathname : u.href;
}

export function enc(part) {
  return encodeURIComponent(part);
}

/** An element: ``h("a", {href: "/"}, "text", child)``; strings become text, never HTML. */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (name.startsWith("on")) el.addEventListener(name.slice(2), value);
    else if (name === "dataset") Object.assign(el.dataset, value);
    else el.setAttribute(name, value === true ? "" : String(value));
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

/** Fill a ``<dl>`` from ``[term, value]`` pairs (a value may be a node). */
export function facts(dl, pairs) {
  dl.replaceChildren();
  for (const [term, value, id] of pairs) {
    if (value === undefined) continue;
    dl.append(h("dt", {}, term), h("dd", { id }, value ?? "—"));
  }
  dl.hidden = false;
}

export function state(id, message, kind = "") {
  const el = document.getElementById(id);
  el.textContent = message;
  el.className = `state ${kind}`.trim();
  return el;
}

/** A number without floating-point noise (-7.52, not -7.5200000000000005). */
export function tidy(value, digits = 4) {
  return Number(Number(value).toFixed(digits));
}

/** Metres with 3 decimals ("0.250 m"); "—" for missing values. */
export function metres(value, digits = 3) {
  return value === null || value === undefined ? "—" : `${Number(value).toFixed(digits)} m`;
}

export function bytes(n) {
  if (n < 1024) return `${n} B`;
  const units = ["KiB", "MiB", "GiB"];
  let v = n;
  let i = -1;
  do {
    v /= 1024;
    i += 1;
  } while (v >= 1024 && i < units.length - 1);
  return `${v.toFixed(v < 10 ? 1 : 0)} ${units[i]}`;
}

export function when(iso) {
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}

export function downloads(links, names = ["yaml", "pgm", "png", "json"]) {
  const labels = { yaml: "YAML", pgm: "PGM", png: "PNG", json: "OccupancyGrid JSON" };
  return h(
    "span",
    { class: "downloads" },
    names
      .filter((n) => links[n])
      .map((n) => h("a", { href: local(links[n]), download: "" }, labels[n] || n)),
  );
}

/** Show ``message`` in the page's alert area (``null`` hides it). */
export function notice(message, nodes = []) {
  const el = document.getElementById("notice");
  if (!message) {
    el.hidden = true;
    el.replaceChildren();
    return;
  }
  el.replaceChildren(h("p", {}, message, ...nodes));
  el.hidden = false;
}

function askForKey(message) {
  const has = Boolean(apiKey());
  if (has) {
    notice(`The API refused the saved key (${message}). Enter another in the API key field above.`);
  } else {
    notice("This server needs an API key to read. Enter it in the API key field above ", [
      "(an administrator makes one with ",
      h("code", {}, "mapyard admin create-key"),
      ").",
    ]);
  }
  document.getElementById("api-key").focus();
}

function keyForm() {
  const form = document.getElementById("key-form");
  const input = document.getElementById("api-key");
  const shown = document.getElementById("key-state");
  const key = apiKey();
  shown.textContent = key ? `saved (${key.split("_").slice(0, 2).join("_")}…)` : "none saved";
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    setKey(input.value.trim());
    location.reload();
  });
  document.getElementById("key-forget").addEventListener("click", () => {
    setKey("");
    location.reload();
  });
  const page = document.getElementById("main").dataset.page;
  const nav = document.querySelector(`[data-nav="${page}"]`);
  if (nav) nav.setAttribute("aria-current", "page");
}

/** Run a page's ``load``; failures other than the key prompt go to the given status line. */
export async function start(load, statusId) {
  keyForm();
  try {
    await load();
  } catch (err) {
    if (statusId)
      state(statusId, err.status === 401 ? "An API key is needed." : err.message, "error");
    if (!(err instanceof ApiError)) console.error(err);
  }
}

/** Upload a robot description (and an optional mesh archive) as multipart; returns the robot. */
export async function uploadRobot(file, id = "", meshes = null) {
  const form = new FormData();
  form.append("file", file, file.name);
  if (meshes) form.append("meshes", meshes, meshes.name);
  if (id) form.append("id", id);
  return api("/api/v1/robots", { method: "POST", body: form });
}

/** "0.050 m to 1.200 m" for a robot's height band above the floor. */
export function band(b) {
  if (!b) return "—";
  const [lo, hi] = b.above_floor || [b.z_min, b.z_max];
  return `${metres(lo)} to ${metres(hi)}`;
}
