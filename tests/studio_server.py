"""The cage studio as a real server on a free loopback port, and a headless Chromium
(Debian's ``chromium``; no browser is downloaded), for the browser tests and benchmarks."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@contextmanager
def studio_server(outputs: Path, *args: str):
    """``python -m cagelearn.studio --port 0`` under ``outputs``; yields its URL."""
    process = subprocess.Popen(
        [sys.executable, "-m", "cagelearn.studio", "--port", "0", "--outputs", str(outputs),
         *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        url, deadline, seen = None, time.time() + 120, []
        while url is None and time.time() < deadline:
            line = process.stdout.readline()
            if not line and process.poll() is not None:
                break
            seen.append(line)
            found = re.search(r"http://127\.0\.0\.1:\d+/", line)
            url = found.group(0) if found else None
        if url is None:
            raise RuntimeError("the studio did not start:\n" + "".join(seen))
        yield url
    finally:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()


@contextmanager
def chromium_page(width: int = 1250, height: int = 900):
    """A page of a headless Chromium (Playwright driving Debian's binary)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            context = browser.new_context(viewport={"width": width, "height": height},
                                          accept_downloads=True)
            yield context.new_page()
        finally:
            browser.close()


def small_budget(page, samples: int = 300) -> None:
    """Fill the plan form with a budget small enough for a test (no hold trials beyond 1)."""
    for field, value in (("n_samples", samples), ("n_formations", 100), ("refine_rounds", 1),
                         ("robust_rounds", 0), ("extra_sample_rounds", 0)):
        page.fill(f"#b-{field}", str(value))
    page.fill("#hold-trials", "1")
