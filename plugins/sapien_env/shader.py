"""The shader pack our cameras use: SAPIEN's forward "minimal" pack without image-based lighting.

The "minimal" pack lights every pixel from an environment map as well as from the scene's
lights: it samples the map for the diffuse and specular terms and for the background, and it
declares a BRDF look-up table that scales the specular term. Our scenes set no environment map,
and the one SAPIEN binds instead is black (the frames are the same without it): every sample is
zero and adds nothing. Yet on lavapipe the samples cost about a fifth of each picture, and
SAPIEN builds the 512×512 table with a compute shader at a process's first picture (about 20
CPU-seconds, every process, every worker). So we derive the
pack from the installed SAPIEN at run time: each environment-map sample becomes zero, the
table's declaration goes and its one lookup becomes zero; everything else is SAPIEN's own file.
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
_ENVIRONMENT = "samplerEnvironment"
_ENVIRONMENT_DECLARATION = re.compile(r"^layout\(set = \d+, binding = \d+\) uniform samplerCube samplerEnvironment;$",
                                      re.MULTILINE)
_ENVIRONMENT_SAMPLE = re.compile(r"textureLod\(samplerEnvironment, [^()]*\)")
_BLACK = "vec4(0.0)"


def _derive(source: str) -> str | None:
    """``source`` without image-based lighting, or None when it does not read as expected."""
    if "samplerBRDFLUT" in source:
        declared = len(_DECLARATION.findall(source))
        used = len(_LOOKUP.findall(source))
        if declared != 1 or used > 1 or source.count("samplerBRDFLUT") != declared + used:
            return None
        source = _LOOKUP.sub(_ZERO, _DECLARATION.sub("", source))
    samples = len(_ENVIRONMENT_SAMPLE.findall(source))
    if source.count(_ENVIRONMENT) != len(_ENVIRONMENT_DECLARATION.findall(source)) + samples:
        return None  # the map is used in a way we do not know to be zero
    return _ENVIRONMENT_SAMPLE.sub(_BLACK, source)


def _sources() -> dict[str, str]:
    return {p.name: p.read_text(encoding="utf-8") for p in sorted(STOCK.iterdir()) if p.is_file()}


def _derived_sources() -> dict[str, str] | None:
    out = {}
    for name, text in _sources().items():
        derived = _derive(text)
        if derived is None:
            return None
        out[name] = derived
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
