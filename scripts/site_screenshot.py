"""A PNG of a built leaderboard page or VQA report, taken in headless Chromium (the README's pictures).

    python scripts/site_screenshot.py leaderboard/site/index.html docs/leaderboard.png
    python scripts/site_screenshot.py runs/vqa-blind/report.html docs/vqa-report.png --max-height 1600

Needs Playwright's Python package and a Chromium (Debian's ``chromium``; ``--chromium`` names
another binary).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("page", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--max-height", type=int, default=0, help="Keep only the page's top this many px (0: all).")
    args = parser.parse_args()

    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": args.width, "height": 800})
        page.goto(args.page.resolve().as_uri())
        page.wait_for_load_state("load")
        if args.max_height:
            width = page.evaluate("document.documentElement.scrollWidth")
            height = min(args.max_height, page.evaluate("document.documentElement.scrollHeight"))
            page.set_viewport_size({"width": args.width, "height": height})
            clip = {"x": 0, "y": 0, "width": min(width, args.width), "height": height}
            page.screenshot(path=str(args.out), clip=clip)
        else:
            page.screenshot(path=str(args.out), full_page=True)
        browser.close()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
