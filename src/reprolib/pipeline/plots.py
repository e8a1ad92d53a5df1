"""``dvc plots`` pages that render offline.

DVC's default HTML page loads Vega, Vega-Lite and Vega-Embed from a CDN, so it stays blank without
network. :func:`write_offline_template` writes a page template with those libraries inlined (bundled
by vl-convert, which ships them); :func:`main` passes it to ``dvc plots show|diff --html-template``::

    python -m reprolib.pipeline.plots show                # the committed run  (make plots)
    python -m reprolib.pipeline.plots diff HEAD <exp>     # an experiment beside the committed run

The curves themselves are declared in ``dvc.yaml`` (``plots:``, from ``reprolib.pipeline.stages.PLOTS``).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .atomic import atomic_path

TEMPLATE = Path(".dvc/tmp/offline_plots.html")
PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>reprolib: dvc plots</title>
<script>{bundle}</script>
<style>body {{ font-family: sans-serif; }} table {{ border-spacing: 15px; }}</style>
</head>
<body>
{{plot_divs}}
</body>
</html>
"""


def write_offline_template(path: Path | str = TEMPLATE) -> Path:
    """Write the page template (``{plot_divs}`` is DVC's placeholder; no ``{scripts}``, so no CDN)."""
    import vl_convert

    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(PAGE.format(bundle=vl_convert.javascript_bundle()), encoding="utf-8")
    return path


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in ("show", "diff"):
        print("usage: python -m reprolib.pipeline.plots show|diff [dvc plots arguments]", file=sys.stderr)
        return 2
    template = write_offline_template()
    return subprocess.call(["dvc", "plots", *argv, "--html-template", str(template)])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
