"""The shader pack our cameras use: SAPIEN's forward "minimal" pack without its BRDF look-up table.

The "minimal" pack declares a BRDF look-up table for image-based lighting. SAPIEN builds that
table (512×512) with a compute shader when a process takes its first picture. On lavapipe this
costs about 20 CPU-seconds, every process, every worker. The table only scales the environment
map's specular reflection, and our scenes have no environment map: the sampled colour is black and
the term is zero. So we derive the pack from the installed SAPIEN at run time. The derived pack
drops the table's declaration and makes that one term zero; everything else is SAPIEN's own file.
``tests/plugins/sapien_env/test_shader.py`` checks that frames are byte-identical with both packs.

The derived pack is written once per SAPIEN installation under the step cache
(``$STEP_CACHE_DIR`` or ``~/.cache/step``). If SAPIEN's files no longer read as expected, the
stock pack is used: it is slower, with the same pictures.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import re
import shutil
import tempfile
from pathlib import Path

import sapien

from .params import step_cache_root

log = logging.getLogger(__name__)

STOCK = Path(sapien.__file__).parent / "vulkan_shader" / "minimal"
_SHARED = "common"  # the sibling folder the pack's files include from (``../common/...``)
_DECLARATION = re.compile(r"^layout\(set = \d+, binding = \d+\) uniform sampler2D samplerBRDFLUT;\n", re.MULTILINE)
_LOOKUP = re.compile(r"texture\(samplerBRDFLUT, [^;]*\)\.xy;")
_ZERO = "vec2(0.0);  // step: no environment map, so no BRDF look-up table (see step_plugins.sapien_env.shader)"


def _derive(source: str) -> str | None:
    """``source`` without the look-up table, or None when it does not read as expected."""
    declared = len(_DECLARATION.findall(source))
    used = len(_LOOKUP.findall(source))
    if declared != 1 or used > 1 or source.count("samplerBRDFLUT") != declared + used:
        return None
    return _LOOKUP.sub(_ZERO, _DECLARATION.sub("", source))


def _sources() -> dict[str, str]:
    return {p.name: p.read_text(encoding="utf-8") for p in sorted(STOCK.iterdir()) if p.is_file()}


def _derived_sources() -> dict[str, str] | None:
    out = {}
    for name, text in _sources().items():
        if "samplerBRDFLUT" not in text:
            out[name] = text
        elif (derived := _derive(text)) is not None:
            out[name] = derived
        else:
            return None
    return out


def _write(sources: dict[str, str], folder: Path) -> None:
    """Write the pack to ``folder/minimal`` beside a link to SAPIEN's shared folder, atomically
    (two worker processes may race to write it)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".tmp-", dir=folder.parent))
    try:
        (staging / "minimal").mkdir()
        for name, text in sources.items():
            (staging / "minimal" / name).write_text(text, encoding="utf-8")
        (staging / _SHARED).symlink_to(STOCK.parent / _SHARED, target_is_directory=True)
        os.rename(staging, folder)
    except OSError:
        if not (folder / "minimal").is_dir():
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@functools.cache
def shader_dir() -> str:
    """The pack for :func:`~step_plugins.sapien_env.scene.add_camera`: the derived one, else SAPIEN's."""
    sources = _derived_sources()
    if sources is None:
        log.warning("SAPIEN %s's minimal shader pack changed; using it as it is (each process's first "
                    "picture builds a BRDF table: seconds on a CPU renderer)", sapien.__version__)
        return str(STOCK)
    # the pack links to this installation's shared folder: another installation gets its own pack
    digest = hashlib.sha256(repr([str(STOCK), sorted(sources.items())]).encode()).hexdigest()[:16]
    folder = step_cache_root() / "sapien_shader" / f"{sapien.__version__}-{digest}"
    try:
        if not (folder / "minimal").is_dir():
            _write(sources, folder)
    except OSError as exc:
        log.warning("could not write the shader pack to %s (%s); using SAPIEN's own", folder, exc)
        return str(STOCK)
    return str(folder / "minimal")
