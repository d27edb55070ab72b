#!/usr/bin/env python3
"""Render, check or screenshot the leaderboard (maintenance helper around `mvbench leaderboard`).

    python tools/leaderboard/render_leaderboard.py                    # = mvbench leaderboard
    python tools/leaderboard/render_leaderboard.py --check            # exit 1 when runs or rendering are stale
    python tools/leaderboard/render_leaderboard.py --screenshot docs/leaderboard-page.png [--sort recall]

The screenshot opens leaderboard/index.html in headless Chromium (tools/leaderboard/headless_chromium.py),
optionally clicks a column header of the first table, and saves a PNG of the page.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))      # headless_chromium.py, beside this file


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--board-dir", default=str(REPO / "leaderboard"))
    ap.add_argument("--check", action="store_true", help="verify runs and that the rendering is up to date")
    ap.add_argument("--screenshot", metavar="PNG", help="save a screenshot of index.html")
    ap.add_argument("--sort", metavar="COLUMN", help="click this header of the first table first")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=0, help="clip the screenshot to this height (0 = full page)")
    ap.add_argument("--force", action="store_true", help="overwrite the screenshot")
    a = ap.parse_args(argv)

    from mvbench.errors import MvbenchError
    from mvbench.leaderboard import check, render
    try:
        if a.check:
            problems = check(a.board_dir)
            for p in problems:
                print(p, file=sys.stderr)
            print("up to date" if not problems else f"{len(problems)} problem(s)")
            return 1 if problems else 0
        if not a.screenshot:
            for p in render(a.board_dir):
                print(f"wrote {p}")
            return 0
    except MvbenchError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    from headless_chromium import Chromium
    from mvbench.fileio import write_bytes
    page_path = Path(a.board_dir) / "index.html"
    t0 = time.perf_counter()
    with Chromium(width=a.width, height=a.height or 900) as browser:
        page = browser.open(page_path.resolve().as_uri())
        if a.sort:
            page.click(f"table.lb th[data-key={a.sort}]")
        page.evaluate("window.scrollTo(0, 0)")
        png = page.screenshot(full_page=not a.height)
        errors = page.errors
    if errors:
        print("page errors: " + "; ".join(errors), file=sys.stderr)
        return 1
    write_bytes(a.screenshot, png, force=a.force)
    print(f"wrote {a.screenshot} ({len(png)} bytes, {time.perf_counter() - t0:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
