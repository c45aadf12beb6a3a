"""The cage studio in a real headless Chromium against the real server (``python -m
cagelearn.studio`` on a free port): load, upload and plan, drag, heatmap, export round trip."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from cagelearn.planning.schema import validate_proposals

pytest.importorskip("playwright", reason="the browser tests need playwright (the dev extra)")
from studio_server import CHROMIUM, chromium_page, small_budget, studio_server

if not os.path.exists(CHROMIUM):
    if os.environ.get("CI"):
        raise RuntimeError(f"no Chromium at {CHROMIUM}: apt-get install -y chromium")
    pytest.skip("no Chromium (apt-get install -y chromium)", allow_module_level=True)

DRILL = Path("tests/data/drill_photo.jpg")


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    outputs = tmp_path_factory.mktemp("studio")
    with studio_server(outputs) as url, chromium_page() as page:
        page.studio_url, page.outputs = url, outputs
        page.messages = []
        page.on("pageerror", lambda error: page.messages.append(str(error)))
        yield page
    assert not page.messages, page.messages


def text(page, selector: str) -> str:
    return page.inner_text(selector).strip()


def test_the_page_loads(page):
    page.goto(page.studio_url)
    page.wait_for_selector("body[data-ready='1']", state="attached", timeout=30_000)
    assert page.title() == "cage studio"
    assert page.locator("#named-select option").count() > 5
    assert page.locator("#shipped-select option").count() > 50


def test_an_upload_plans_and_draws_a_verified_proposal(page):
    page.set_input_files("#file-input", str(DRILL))
    page.wait_for_function("window.studio.object !== null", timeout=30_000)
    assert "drill_photo.jpg" in text(page, "#object-info")
    small_budget(page)
    page.click("#plan-button")
    page.wait_for_selector(".proposal", timeout=120_000)
    first = page.locator("#proposals .proposal").first
    assert "verified" in first.inner_text() and "Q_cl" in first.inner_text()
    assert "robust:" in first.inner_text() and "from:" in first.inner_text()
    assert page.evaluate("window.studio.document.proposals.every(p => p.verified)")
    assert text(page, "#plan-status").startswith("done")
    page.wait_for_function("window.studio.label && window.studio.net", timeout=30_000)


def test_dragging_a_tool_changes_the_shown_qcl_and_p_cage(page):
    """Tool 0 dragged 12 units straight away from the object opens the verified cage: the
    labeller's Q_cl and the network's p_cage both change."""
    before = text(page, "#label-qcl"), text(page, "#net-pcage")
    n = page.evaluate("window.studio.latency.length")
    x, y = page.evaluate("window.studio.toolCanvasCenter(0)")
    cx, cy = page.evaluate("""(() => { const d = window.studio.object.disks;
        const m = (k) => d.reduce((s, v) => s + v[k], 0) / d.length;
        return window.studio.pagePoint(m(0), m(1)); })()""")
    per_unit = (page.evaluate("window.studio.pagePoint(1, 0)[0]")
                - page.evaluate("window.studio.pagePoint(0, 0)[0]"))
    away = np.array([x - cx, y - cy]) / np.hypot(x - cx, y - cy) * 12.0 * per_unit
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + away[0], y + away[1], steps=6)
    page.mouse.up()
    page.wait_for_function(f"window.studio.latency.length >= {n + 2}", timeout=30_000)
    after = text(page, "#label-qcl"), text(page, "#net-pcage")
    assert after[0] != before[0] and after[1] != before[1]
    assert "ms" in text(page, "#label-ms") and "ms" in text(page, "#net-ms")


def test_the_heatmap_appears(page):
    page.click("#heatmap-button")
    page.wait_for_function("window.studio.heat !== null", timeout=60_000)
    assert page.evaluate("window.studio.heat.total") > 100
    assert page.evaluate("window.studio.heat.region.length") >= 1  # never empty
    page.wait_for_function("window.studio.truth && window.studio.truth.labelled > 0",
                           timeout=60_000)
    assert "predicted region" in text(page, "#heatmap-status")
    assert "expected IoU" in text(page, "#heatmap-status")
    page.wait_for_function("window.studio.truth && window.studio.truth.verified",
                           timeout=60_000)  # the verified region comes before the rest
    truth = page.evaluate("window.studio.truth")
    assert set(truth["verified"]["certified"]) <= set(truth["in_cage"])
    assert "verified region" in text(page, "#heatmap-status")
    blue = page.evaluate("""() => { const c = document.getElementById('canvas');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i+2] > d[i] + 30) n++;
        return n; }""")
    assert blue > 0  # the heatmap is drawn


def test_the_export_validates_and_round_trips(page, tmp_path):
    with page.expect_download() as download:
        page.click("#export-json")
    path = tmp_path / "proposals.json"
    download.value.save_as(path)
    document = json.loads(path.read_text())
    validate_proposals(document)
    assert document["proposer"] == "planner" and document["query"] == DRILL.name
    shown = [[p["tool_kinds"], p["tool_poses"]] for p in document["proposals"]]
    page.set_input_files("#file-input", str(path))
    page.wait_for_function("window.studio.object.kind === 'disks' && window.studio.object.name"
                           f" === {json.dumps(DRILL.name)}", timeout=30_000)  # the file's
    again = page.evaluate("window.studio.document.proposals.map(p => [p.tool_kinds, "
                          "p.tool_poses])")
    assert again == shown
    assert page.locator("#proposals .proposal").count() == len(shown)
    with page.expect_download() as download:
        page.click("#export-png")
    assert Path(download.value.path()).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    files = [p for p in page.outputs.rglob("*") if p.is_file()]
    assert files and all("sessions" in p.parts for p in files)


def test_a_bad_upload_shows_a_message_in_the_page(page, tmp_path):
    empty = tmp_path / "nothing.png"
    empty.write_bytes(b"")
    page.set_input_files("#file-input", str(empty))
    page.wait_for_selector("#message:not([hidden])")  # first "reading ...", then the error
    page.wait_for_function("document.querySelector('#message').textContent.includes('empty')",
                           timeout=30_000)
    assert "nothing.png" in text(page, "#message")
    page.select_option("#named-select", "hook")
    page.click("#load-picked")
    page.wait_for_function("window.studio.object.name === 'named:hook'")
