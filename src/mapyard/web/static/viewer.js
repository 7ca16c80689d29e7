// A pan/zoom viewer of one 2D map: Leaflet with L.CRS.Simple, one map unit = one metre.
//
// The image bounds come from the map's own YAML (map_server format): the lower-left corner is
// `origin` (x, y; yaw 0) and the image spans width x height cells of `resolution` metres. In
// CRS.Simple a LatLng is (y, x), so the mouse position reads directly in map-frame metres.

import { local } from "./common.js";

/** ``resolution``, ``origin`` and the other scalar fields of a map_server YAML. */
export function parseMapYaml(text) {
  const meta = {};
  for (const raw of text.split("\n")) {
    const line = raw.replace(/#.*$/, "").trim();
    const m = /^([A-Za-z_]+)\s*:\s*(.*)$/.exec(line);
    if (!m) continue;
    const [, key, value] = m;
    if (value.startsWith("[")) meta[key] = value.replace(/[[\]]/g, "").split(",").map(Number);
    else if (value !== "" && !Number.isNaN(Number(value))) meta[key] = Number(value);
    else meta[key] = value.replace(/^["']|["']$/g, "");
  }
  if (!(meta.resolution > 0) || !Array.isArray(meta.origin) || meta.origin.length < 2) {
    throw new Error("the map's YAML has no usable resolution and origin");
  }
  return meta;
}

function loadImage(url) {
  return new Promise((resolve, reject) => {
    const img = new Image();
    img.onload = () => resolve(img);
    img.onerror = () => reject(new Error(`could not load the map image ${url}`));
    img.src = url;
  });
}

const Position = L.Control.extend({
  options: { position: "bottomleft" },
  onAdd(map) {
    const div = L.DomUtil.create("div", "leaflet-control map-position");
    div.setAttribute("aria-live", "off");
    div.textContent = "x —, y — (m)";
    map.on("mousemove", (e) => {
      div.textContent = `x ${e.latlng.lng.toFixed(2)} m, y ${e.latlng.lat.toFixed(2)} m`;
      div.dataset.x = e.latlng.lng;
      div.dataset.y = e.latlng.lat;
    });
    return div;
  },
});

/**
 * Show ``map2d`` (an API 2D map: ``links.yaml``, ``links.png``) in ``container``.
 * Returns ``{map, meta, bounds, width, height}``; a container shows one map at a time.
 */
export async function showMap(container, map2d, label) {
  if (container._viewer) {
    container._viewer.map.remove();
    container._viewer = null;
  }
  const yamlText = await (await fetch(local(map2d.links.yaml))).text();
  const meta = parseMapYaml(yamlText);
  const png = local(map2d.links.png);
  const img = await loadImage(png);
  const [ox, oy, yaw = 0] = meta.origin;
  const width = img.naturalWidth * meta.resolution;
  const height = img.naturalHeight * meta.resolution;
  const bounds = L.latLngBounds([oy, ox], [oy + height, ox + width]);
  const map = L.map(container, {
    crs: L.CRS.Simple,
    minZoom: -8,
    maxZoom: 8,
    zoomSnap: 0.25,
    zoomDelta: 0.5,
    attributionControl: false,
  });
  L.imageOverlay(png, bounds, {
    className: "grid-image",
    alt: `${label}: ${img.naturalWidth} × ${img.naturalHeight} cells of ${meta.resolution} m`,
  }).addTo(map);
  L.circleMarker([0, 0], { radius: 4, color: "#c0392b", weight: 2, fillOpacity: 0.8 })
    .bindTooltip("map origin (0, 0)")
    .addTo(map);
  L.control.scale({ imperial: false, metric: true, maxWidth: 140 }).addTo(map);
  new Position().addTo(map);
  map.fitBounds(bounds);
  container.dataset.origin = `${ox},${oy}`;
  container.dataset.resolution = meta.resolution;
  if (yaw !== 0) container.dataset.yaw = yaw;
  const viewer = { map, meta, bounds, width: img.naturalWidth, height: img.naturalHeight };
  container._viewer = viewer;
  return viewer;
}
