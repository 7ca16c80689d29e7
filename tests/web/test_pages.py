"""The pages in a real browser: the key field, an environment, a map request, a robot.

Each test does what a person would (fill forms, pick files, click) and checks what the page shows
against the API's own answers, fetched separately, and against the downloaded files themselves
(the PGM's size and pixels, the YAML's origin and resolution).
"""

from __future__ import annotations

import io
import re
from typing import Any

import numpy as np
import pytest
import yaml
from defusedxml import ElementTree
from PIL import Image

from tests.service.conftest import Server
from tests.web.conftest import Browser, Dataset, screenshot

pytestmark = [pytest.mark.service]

LOADED = "s => { const i = document.querySelector(s); return !!i?.complete && i.naturalWidth > 0; }"
NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
SHOWN = 5e-4  # metres are shown with 3 decimals


def numbers(text: str) -> list[float]:
    return [float(v) for v in NUMBER.findall(text)]


def natural_size(page: Any, selector: str) -> tuple[int, int]:
    w, h = page.eval_on_selector(selector, "i => [i.naturalWidth, i.naturalHeight]")
    return int(w), int(h)


def pgm(data: bytes) -> np.ndarray:
    """Pixels of a binary (P5, 8-bit) PGM, parsed here rather than by the code under test."""
    fields: list[bytes] = []
    pos = 0
    while len(fields) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end : end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    assert fields[0] == b"P5" and fields[3] == b"255"
    w, h = int(fields[1]), int(fields[2])
    return np.frombuffer(data[pos + 1 : pos + 1 + w * h], np.uint8).reshape(h, w)


def check_pointer(page: Any, viewer: str, meta: dict[str, Any], width: int, height: int) -> None:
    """The pointer's position over the map reads in map-frame metres (YAML origin, resolution)."""
    img = page.locator(f"{viewer} .leaflet-image-layer")
    img.scroll_into_view_if_needed()
    box = img.bounding_box()
    ox, oy = meta["origin"][:2]
    res = meta["resolution"]
    tolerance = 2 * width * res / box["width"] + 0.01  # two screen pixels, and the shown rounding
    for fx, fy in ((0.25, 0.3), (0.7, 0.65)):
        page.mouse.move(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
        x, y = numbers(page.inner_text(f"{viewer} .map-position"))
        assert x == pytest.approx(ox + fx * width * res, abs=tolerance)
        assert y == pytest.approx(oy + (1 - fy) * height * res, abs=tolerance)


def test_key_field_unlocks_reads(browser: Browser) -> None:
    server = browser.server
    page = browser.open("/", key=None)
    notice = page.locator("#notice")
    notice.wait_for(state="visible")
    assert "needs an API key" in notice.inner_text()
    assert page.locator("#environments").is_hidden()
    screenshot(page, "key-needed")

    page.fill("#api-key", server.key)
    with page.expect_request(lambda r: "/api/v1/environments" in r.url) as sent:
        page.click("#key-form button[type=submit]")
    assert sent.value.all_headers()["authorization"] == f"Bearer {server.key}"
    page.wait_for_function("() => !document.querySelector('#list-state').textContent.includes('…')")
    assert notice.is_hidden()
    assert page.evaluate("localStorage.getItem('mapyard.apiKey')") == server.key
    assert "saved" in page.inner_text("#key-state")

    page.click("#key-forget")
    notice.wait_for(state="visible")
    assert page.evaluate("localStorage.getItem('mapyard.apiKey')") is None


def test_a_refused_key_is_said_so(browser: Browser) -> None:
    page = browser.open("/robots", key="myd_000000000000_not-a-key")
    notice = page.locator("#notice")
    notice.wait_for(state="visible")
    assert "refused the saved key" in notice.inner_text()


def test_environment_page_upload_preview_and_maps(browser: Browser, dataset: Dataset) -> None:
    server = browser.server
    uid = f"{dataset.name}-web"
    page = browser.open("/")
    page.fill("#env-name", f"{dataset.env_name} (web)")
    page.fill("#env-uid", uid)
    page.click("#create-form button[type=submit]")
    page.wait_for_url(f"**/environments/{uid}")
    page.wait_for_selector("#upload-box[open]")
    page.set_input_files("#map-file", str(dataset.map_path))
    page.click("#upload-form button[type=submit]")
    page.wait_for_selector("#versions tbody tr")

    with server.client() as c:
        version = c.get(f"/api/v1/environments/{uid}/maps/latest").json()
        stats = version["statistics"]
        assert page.inner_text("#stat-nodes") == str(stats["nodes"])
        assert page.inner_text("#stat-leaves") == str(stats["leaves"])
        assert page.inner_text("#stat-occupied") == str(stats["occupied_leaves"])
        bt = c.get(page.get_attribute("#versions tbody tr a[download]", "href"))
        assert bt.content == dataset.map_path.read_bytes()

        # The preview: the projection from above the floor to below the ceiling (or all).
        page.wait_for_function(LOADED, arg="#preview-img")
        caption = page.locator("#preview-caption")
        z_min, z_max = (float(caption.get_attribute(f"data-z-{k}")) for k in ("min", "max"))
        assert z_min == pytest.approx(stats["floor"] + 0.05)
        top = stats["bbox_max"][2] if stats["ceiling"] is None else stats["ceiling"]
        assert top - stats["resolution"] <= z_max <= top
        legacy = c.post(
            "/api/service/3dto2dmap", json={"env": uid, "z_min": str(z_min), "z_max": str(z_max)}
        ).json()
        pixels = pgm(c.get(legacy[0]["2dmap"]["pgm"]).content)
        shown = c.get(page.get_attribute("#preview-img", "src")).content
        assert natural_size(page, "#preview-img") == (pixels.shape[1], pixels.shape[0])
        assert np.array_equal(np.asarray(Image.open(io.BytesIO(shown))), pixels)

        # The 2D maps: listed, one in the viewer, the pointer in map-frame metres, downloads.
        page.wait_for_function(LOADED, arg="#viewer .leaflet-image-layer")
        assert "(preview)" in page.inner_text("#maps tbody")
        m = c.get(f"/api/v1/maps2d/{page.get_attribute('#viewer', 'data-key')}").json()
        assert natural_size(page, "#viewer .leaflet-image-layer") == (m["width"], m["height"])
        meta = yaml.safe_load(c.get(m["links"]["yaml"]).text)
        check_pointer(page, "#viewer", meta, m["width"], m["height"])
        row = page.locator(f'#maps tbody tr[data-key="{m["key"]}"]')
        for link in row.locator(".downloads a").all():
            assert c.get(link.get_attribute("href")).status_code == 200
    screenshot(page, f"environment-{dataset.name}")


def test_request_page_upload_robot_and_both_maps(browser: Browser, stocked: Dataset) -> None:
    server, d = browser.server, stocked
    robot_id = f"{d.robot_id}-web"
    page = browser.open(f"/request?environment={d.name}")
    page.wait_for_function("() => document.querySelector('#env-select').value !== ''")
    assert page.input_value("#env-select") == d.name
    page.click("#upload-box summary")
    page.set_input_files("#robot-file", str(d.robot_path))
    page.fill("#robot-id", robot_id)
    page.click("#robot-form button[type=submit]")
    page.wait_for_function(f"() => document.querySelector('#robot-select').value === '{robot_id}'")
    lasers = page.eval_on_selector_all("#laser-select option", "os => os.map(o => o.value)")
    assert d.laser in lasers
    page.select_option("#laser-select", d.laser)
    page.click("#request-button")
    for kind in ("localization", "navigation"):
        page.wait_for_function(LOADED, arg=f"#viewer-{kind} .leaflet-image-layer")

    body = {"environment": d.name, "robot": robot_id, "laser": d.laser}
    with server.client() as c:
        entry = c.post("/api/v1/map-requests", json=body).json()["results"][0]
        p = entry["parameters"]
        (laser_height,) = numbers(page.inner_text("#laser-height"))
        assert laser_height == pytest.approx(p["laser_height"], abs=SHOWN)
        (slice_z,) = numbers(page.inner_text("#slice-z"))
        assert slice_z == pytest.approx(p["slice_z"], abs=SHOWN)
        assert numbers(page.inner_text("#band")) == pytest.approx(
            [p["z_min"], p["z_max"]], abs=SHOWN
        )
        assert page.inner_text("#answer-laser") == d.laser
        for kind in ("localization", "navigation"):
            m = entry[kind]
            viewer = f"#viewer-{kind}"
            assert page.get_attribute(viewer, "data-key") == m["key"]
            assert natural_size(page, f"{viewer} .leaflet-image-layer") == (m["width"], m["height"])
            src = page.get_attribute(f"{viewer} .leaflet-image-layer", "src")
            assert c.get(src).content == c.get(m["links"]["png"]).content
        meta = yaml.safe_load(c.get(entry["navigation"]["links"]["yaml"]).text)
        nav = entry["navigation"]
        check_pointer(page, "#viewer-navigation", meta, nav["width"], nav["height"])
    assert f"robot={robot_id}" in page.url
    screenshot(page, f"request-{d.name}")


def test_robot_page_laser_band_footprint_links(browser: Browser, stocked: Dataset) -> None:
    server, d = browser.server, stocked
    with server.client() as c:
        robot = c.get(f"/api/v1/robots/{d.robot_id}").json()
    page = browser.open(f"/robots/{d.robot_id}")
    page.wait_for_selector("#robot-body:not([hidden])")
    laser = robot["laser"]
    assert page.inner_text("#laser-link") == laser["link"]
    (height,) = numbers(page.inner_text("#laser-height"))
    assert height == pytest.approx(laser["height_above_floor"], abs=SHOWN)
    assert numbers(page.inner_text("#laser-pose")) == pytest.approx(
        laser["xyz"] + laser["rpy"], abs=SHOWN
    )
    band = robot["height_band"]["above_floor"]
    assert numbers(page.inner_text("#band")) == pytest.approx(band, abs=SHOWN)
    (radius,) = numbers(page.inner_text("#footprint-radius"))
    assert radius == pytest.approx(robot["footprint"]["radius"], abs=SHOWN)
    corners = page.get_attribute("#top-view polygon", "points").split()
    assert len(corners) == len(robot["footprint"]["polygon"])

    # The links, from the SRDL in the RDF store, are the URDF's own links.
    page.wait_for_function(
        "() => /^\\d+ links/.test(document.querySelector('#links-state').textContent)"
    )
    shown = set(page.locator("#links code").all_inner_texts())
    urdf = ElementTree.parse(d.robot_path).getroot()
    assert shown == {link.get("name") for link in urdf.findall("link")}
    assert page.locator("#links li.laser-link code").all_inner_texts() == sorted(
        set(robot["laser_links"]) & shown
    )
    screenshot(page, f"robot-{d.name}")


def test_robot_upload_on_the_robots_page(browser: Browser, dataset: Dataset) -> None:
    server: Server = browser.server
    page = browser.open("/robots")
    page.set_input_files("#robot-file", str(dataset.robot_path))
    page.fill("#robot-id", f"{dataset.robot_id}-list")
    page.click("#robot-form button[type=submit]")
    page.wait_for_url(f"**/robots/{dataset.robot_id}-list")
    page.wait_for_selector("#robot-body:not([hidden])")
    with server.client() as c:
        assert c.get(f"/api/v1/robots/{dataset.robot_id}-list").status_code == 200
    page.goto(server.url + "/robots")
    page.wait_for_selector(f'#robots tr[data-id="{dataset.robot_id}-list"]')
