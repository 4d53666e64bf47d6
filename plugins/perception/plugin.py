"""Registers the perception stages: Hybrid Map-Egocentric Perception (paper Sec. 3.1)."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry

from .params import AsmParams, GtParams, NoisyParams, SomParams, VoxelParams

_PKG = "step_plugins.perception"


def _noisy_oracle(params: NoisyParams) -> str | None:
    """``noisy`` over ``gt`` is still ground-truth perception, degraded."""
    return "segmentation (noisy)" if params.base == "gt" else None


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Segmenters ``gt`` and ``noisy``, marker prompter ``som``, mapper ``voxel``, renderer ``asm``."""
    registry.add("segmenter", "gt", f"{_PKG}.gt:build", params=GtParams, oracle="segmentation", privileged=True,
                 summary="oracle segmentation from the simulator's instance ids (Oracle Seg.)")
    registry.add("segmenter", "noisy", f"{_PKG}.noisy:build", params=NoisyParams, oracle=_noisy_oracle,
                 privileged=True,  # its base may be the gt oracle, which reads the simulator's ids
                 summary="wraps a segmenter and injects seeded misses, confusions, boundary and floor errors")
    registry.add("marker_prompter", "som", f"{_PKG}.som:build", params=SomParams,
                 summary="numbered traversable ground-grid markers on the view (eq. 2, Set-of-Mark)")
    registry.add("mapper", "voxel", f"{_PKG}.voxel:build", params=VoxelParams,
                 summary="persistent top-down semantic map from back-projected RGB-D (M_t, eq. 3)")
    registry.add("map_renderer", "asm", f"{_PKG}.asm:build", params=AsmParams,
                 summary="Annotated Semantic Map: dilation, goal-aware aggregate, labels, heading-up (eq. 3)")
