"""Write the viewer's one page: ``index.html`` with the run's data, script and style inlined.

A page opened from disk (``file://``) may not fetch files, so the data goes into the page as
JSON; the images are linked by paths relative to the page, so the recorded PNGs are not copied.
"""

from __future__ import annotations

import html
import json
import os
import re
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import quote

from ..errors import UserError
from ..run_folder import write_atomic

PAGE = "index.html"


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath("assets", name).read_text(encoding="utf-8")


def _script_json(data: Any) -> str:
    """JSON safe inside ``<script>``: no ``</`` and no ``<!--`` can end or confuse the element."""
    return json.dumps(data, ensure_ascii=False, separators=(",", ":")).replace("<", "\\u003c")


def _link(prefix: str, path: str) -> str:
    return quote(str(PurePosixPath(prefix) / path) if prefix != "." else path)


def write_site(run: dict[str, Any], out_dir: Path) -> Path:
    """Write the page for ``run`` (from :func:`.load.load_run`) into ``out_dir``; returns its path."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create {out_dir}: {exc.strerror or exc}", hint="choose another folder with --out")
    prefix = Path(os.path.relpath(Path(run["run_dir"]).resolve(), out_dir.resolve())).as_posix()
    episodes = [
        {**episode, "decisions": [
            {**decision, "images": {k: _link(prefix, v) for k, v in decision["images"].items()}}
            for decision in episode["decisions"]
        ]}
        for episode in run["episodes"]
    ]
    data = {**{k: v for k, v in run.items() if k != "run_dir"}, "episodes": episodes}  # no local paths in the page
    parts = {
        "title": html.escape(f"step-view: {run['name']}"),
        "style": _asset("viewer.css"),
        "data": _script_json(data),
        "script": _asset("viewer.js"),
    }
    # one pass, so that a "{{script}}" inside the run's own text is left alone
    page = re.sub(r"\{\{(title|style|data|script)\}\}", lambda m: parts[m.group(1)], _asset("index.html"))
    path = out_dir / PAGE
    try:
        write_atomic(path, page)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror or exc}", hint="choose another folder with --out")
    return path
