"""``python -m benchmarks.studio [--runs 3] [--moves 15]``: the cage studio's timings.

Starts the real server (``python -m cagelearn.studio`` on a free port) and drives a headless
Chromium (Debian's, via Playwright) through it, measuring from the browser:

* page load: navigation start to the page ready (config fetched, session made) and to the
  load event, medians of ``--runs`` fresh loads;
* move-to-update latency: from the end of a drag (mouse up) to the network figures shown and
  to the exact label shown, medians of ``--moves`` small moves (alternating 3 px = 0.3 units
  either way) of a typical formation (three tools at the workspace's edges: not in C_cage) and
  of the planner's best cage on the drill photo (in C_cage), with the server's own time;
* planning time in the page (click to proposals shown; the job's own time) against the query
  CLI (``python eval.py task=acquisition query=...``: wall and ``stats.seconds.total``) on the
  same photo with the same default budget and seed, medians of ``--runs``, and whether both
  gave the same proposals;

and writes two screenshots to ``docs/figures/`` (``--no-figures``: none). Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from benchmarks.cli import run_query
from tests.studio_server import chromium_page, studio_server

ROOT = Path(__file__).resolve().parents[1]
PHOTO = "tests/data/drill_photo.jpg"
FIGURES = ROOT / "docs" / "figures"


def ready(page, url: str) -> dict[str, float]:
    """Load the page; navigation start to ready and to the load event (ms)."""
    page.goto(url)
    page.wait_for_selector("body[data-ready='1']", state="attached", timeout=60_000)
    page.wait_for_load_state("load")
    nav = page.evaluate("performance.getEntriesByType('navigation')[0].toJSON()")
    return {"ready_ms": page.evaluate("window.studio.readyAt"), "load_ms": nav["loadEventEnd"]}


def plan_in_page(page, hold_trials: int = 10) -> float:
    """Plan the loaded object with the default budget; click to proposals shown (s)."""
    page.fill("#hold-trials", str(hold_trials))
    page.evaluate("window.studio.document = null")
    page.click("#plan-button")
    page.wait_for_function("window.studio.document !== null && window.studio.planTimer === null",
                           timeout=300_000)
    return float(page.evaluate("window.studio.planSeconds"))


def moves(page, n: int) -> list[dict]:
    """``n`` small drags of tool 0; the latency entries of each (network, label)."""
    out = []
    for k in range(n):
        count = page.evaluate("window.studio.latency.length")
        x, y = page.evaluate("window.studio.toolCanvasCenter(0)")
        dx = 3 if k % 2 == 0 else -3
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + dx, y, steps=2)
        page.mouse.up()
        page.wait_for_function(f"window.studio.latency.length >= {count + 2}", timeout=30_000)
        out += page.evaluate(f"window.studio.latency.slice({count})")
        page.wait_for_timeout(250)
    return out


def medians(entries: list[dict]) -> dict[str, float]:
    """Median browser and server latency (ms) per figure, and how many labels were in C_cage."""
    result = {}
    for what in ("network", "label"):
        rows = [e for e in entries if e["what"] == what]
        result[f"{what}_ms"] = statistics.median(e["ms"] for e in rows)
        result[f"{what}_server_ms"] = statistics.median(e["server_ms"] for e in rows)
        result[f"{what}_n"] = len(rows)
    result["label_in_cage"] = sum(bool(e.get("in_cage")) for e in entries if e["what"] == "label")
    return result


def screenshot(page, name: str, width: int = 1000) -> Path:
    """The page as a small PNG under docs/figures/."""
    FIGURES.mkdir(parents=True, exist_ok=True)
    raw = np.frombuffer(page.screenshot(), np.uint8)
    image = cv2.imdecode(raw, cv2.IMREAD_COLOR)
    h, w = image.shape[:2]
    small = cv2.resize(image, (width, round(h * width / w)), interpolation=cv2.INTER_AREA)
    path = FIGURES / name
    cv2.imwrite(str(path), small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--moves", type=int, default=15)
    parser.add_argument("--no-figures", action="store_true")
    args = parser.parse_args()
    report: dict = {}
    with tempfile.TemporaryDirectory() as tmp, studio_server(Path(tmp) / "studio") as url, \
            chromium_page() as page:
        loads = [ready(page, url) for _ in range(args.runs + 1)][1:]  # the first warms up
        report["page_load"] = {k: statistics.median(x[k] for x in loads) for k in loads[0]}
        page.set_input_files("#file-input", str(ROOT / PHOTO))
        page.wait_for_function("window.studio.object !== null")
        for _ in range(3):
            page.click("#add-tool")
        page.wait_for_function("window.studio.latency.length >= 2", timeout=60_000)
        report["typical"] = medians(moves(page, args.moves))
        page_plans = []
        for _ in range(args.runs):
            started = time.perf_counter()
            clicked = plan_in_page(page)
            job = page.evaluate("window.studio.document.stats.seconds.total")
            page_plans.append({"page_s": clicked, "planner_s": job,
                               "wall_s": time.perf_counter() - started})
        report["plan_page"] = {k: statistics.median(p[k] for p in page_plans)
                               for k in page_plans[0]}
        report["plan_page_runs"] = page_plans
        report["page_proposals"] = page.evaluate(
            "window.studio.document.proposals.map(p => [p.certificate.q_cl, p.tool_poses])")
        page.wait_for_function("window.studio.label && window.studio.net", timeout=60_000)
        report["best_cage"] = page.evaluate("window.studio.label.in_cage")
        report["c_cage"] = medians(moves(page, args.moves))
        if not args.no_figures:
            page.click("#proposals .proposal")
            page.wait_for_timeout(1500)
            report["figures"] = [str(screenshot(page, "studio_plan.png").relative_to(ROOT))]
            page.click("#heatmap-button")
            page.wait_for_function("window.studio.truth && window.studio.truth.done",
                                   timeout=120_000)
            report["heatmap"] = page.evaluate(
                "({network_s: window.studio.heat.network_seconds, placements: "
                "window.studio.heat.total, truth_s: window.studio.truth.seconds})")
            report["figures"].append(str(screenshot(page, "studio_heatmap.png"
                                                    ).relative_to(ROOT)))
    with tempfile.TemporaryDirectory() as tmp:
        run_query(PHOTO, Path(tmp) / "warm", [])
        cli = [run_query(PHOTO, Path(tmp) / f"run{i}", []) for i in range(args.runs)]
        cli_document = json.loads((Path(tmp) / "run0" / "proposals.json").read_text())
    report["plan_cli"] = {"wall_s": statistics.median(w for w, _ in cli),
                          "planner_s": statistics.median(p for _, p in cli)}
    report["plan_cli_runs"] = [{"wall_s": w, "planner_s": p} for w, p in cli]
    ours = report.pop("page_proposals")
    theirs = [[p["certificate"]["q_cl"], p["tool_poses"]] for p in cli_document["proposals"]]
    report["same_proposals_as_cli"] = ours == theirs
    report["top1_q_cl"] = {"page": ours[0][0] if ours else None,
                           "cli": theirs[0][0] if theirs else None}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
