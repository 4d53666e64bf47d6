"""Params models of the perception stages (pydantic only, so registration stays import-light)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


_CONFIG = ConfigDict(extra="forbid", frozen=True)


class GtParams(BaseModel):
    """Params of the ``gt`` segmenter (the paper's Oracle Seg.)."""

    model_config = _CONFIG

    categories: tuple[str, ...] = Field(
        (),
        description="category vocabulary; empty = the environment's vocabulary",
    )
    traversable: tuple[str, ...] = Field(
        (), description="categories whose pixels are walkable (the paper's ground/carpet); "
        "empty = the environment's traversable categories"
    )


class NoisyParams(BaseModel):
    """Params of the ``noisy`` segmenter: a wrapped segmenter plus seeded, controlled errors.

    The defaults are a moderate detector (10 % of instances missed, 5 % confused, half of the
    masks eroded by 2 px, 5 % of frames without floor, 10 % of floor patches lost); set a rate
    to 0 to switch that error off. Per-instance errors draw one uniform number per
    (instance id, error kind) from a hash of the seed, the episode's seed and (with ``persistence: frame``) the frame counter, so a run is
    reproducible and ``persistence: episode`` keeps an instance missed for the whole episode.
    """

    model_config = _CONFIG

    base: str = Field("gt", description="type of the segmenter to wrap (any registered segmenter)")
    base_params: dict[str, Any] = Field(default_factory=dict, description="params of the wrapped segmenter")
    seed: int | None = Field(None, description="noise seed; None = the recipe's seed")
    miss_instance_rate: float = Field(
        0.1, ge=0.0, le=1.0, description="probability that an object instance is not segmented at all (-1)"
    )
    confusion_rate: float = Field(
        0.05, ge=0.0, le=1.0, description="probability that an object instance gets another object category"
    )
    boundary_px: int = Field(
        -2, ge=-20, le=20, description="boundary error in pixels: negative erodes object masks, positive dilates them"
    )
    boundary_rate: float = Field(
        0.5, ge=0.0, le=1.0, description="fraction of object instances whose boundary is perturbed by boundary_px"
    )
    missed_floor_rate: float = Field(
        0.05, ge=0.0, le=1.0, description="probability per frame that the whole floor (traversable mask) is missed"
    )
    floor_patch_rate: float = Field(
        0.1, ge=0.0, le=1.0, description="fraction of floor patches (patch_px squares) dropped from the mask"
    )
    patch_px: int = Field(16, ge=2, le=256, description="side of a floor patch in pixels")
    persistence: Literal["frame", "episode"] = Field(
        "frame", description="redraw per-instance errors every frame, or keep them for the whole episode"
    )

    @model_validator(mode="after")
    def _no_self_wrap(self) -> NoisyParams:
        if self.base == "noisy" and not self.base_params:
            raise ValueError("noisy cannot wrap itself without params for the inner noisy segmenter")
        return self


class SomParams(BaseModel):
    """Params of the ``som`` marker prompter (the paper's eq. 2 with Set-of-Mark numbering).

    The ground grid is ``(n·s, m·s)`` in the agent's floor frame (n forward, m to the left),
    n = 1…⌊max_forward_m/s⌋ and |m| ≤ ⌊max_lateral_m/s⌋.
    """

    model_config = _CONFIG

    step_m: float = Field(0.25, gt=0.0, le=5.0, description="grid step s in metres (ALFRED's MoveAhead)")
    max_forward_m: float = Field(3.0, gt=0.0, le=50.0, description="depth range: farthest n·s ahead")
    max_lateral_m: float = Field(2.0, ge=0.0, le=50.0, description="lateral range: largest |m·s| to each side")
    floor_z: float = Field(0.0, description="world height of the floor plane the grid lies on")
    depth_tolerance_m: float = Field(
        0.15, ge=0.0, description="a point is occluded when the observed depth is shorter than its own by more "
        "than this (plus 5% of its depth)"
    )
    clearance_px: int = Field(
        2, ge=0, le=20, description="every pixel within this radius of a marker must be traversable"
    )
    overhead_check: bool = Field(
        True, description="drop a point when the view shows a surface in the column above it, up to the camera "
        "height (floor seen under a table; furniture or a wall within overhead_radius_m)"
    )
    overhead_radius_m: float = Field(
        0.1, ge=0.0, le=1.0, description="horizontal radius of the column checked above each point"
    )
    min_spacing_px: float | None = Field(
        None, ge=0.0, description="minimum distance between two markers in pixels; None = 2.4 × marker radius"
    )
    marker_radius_px: int | None = Field(
        None, ge=3, le=100, description="radius of a drawn mark; None = image width / 40 (at least 7)"
    )
    max_markers: int = Field(60, ge=1, le=999, description="keep at most this many markers (nearest first)")


class VoxelParams(BaseModel):
    """Params of the ``voxel`` mapper (the paper's M_t, SemExp-style back-projection)."""

    model_config = _CONFIG

    resolution_m: float = Field(0.05, gt=0.0, le=1.0, description="cell size in x, y and height (metres)")
    shape: tuple[int, int] = Field((480, 480), description="map size in cells (rows = y, cols = x)")
    origin: Literal["start", "fixed"] = Field(
        "start", description="'start': the agent's first position (snapped to the resolution lattice) is the "
        "centre of the middle cell; "
        "'fixed': cell (0, 0)'s corner is at fixed_origin"
    )
    fixed_origin: tuple[float, float] = Field((-12.0, -12.0), description="world (x, y) of cell (0, 0) with origin: fixed")
    floor_z: float = Field(0.0, description="world height of the floor")
    obstacle_min_height_m: float = Field(0.1, ge=0.0, description="lowest obstacle height above the floor")
    obstacle_above_camera_m: float = Field(
        0.1, description="obstacle band top = camera height + this (SemExp uses +1 cm)"
    )
    max_depth_m: float = Field(5.0, gt=0.0, description="ignore depth readings farther than this")
    segmented_obstacles: bool = Field(
        True, description="points the segmenter labels with a non-traversable category are obstacles at any "
        "height up to the band top (the low inside of a bathtub or a bin is not free floor)"
    )
    pixel_stride: int = Field(1, ge=1, le=16, description="use every n-th pixel in u and v (subsampling)")
    fill_gaps_m: float = Field(
        0.5, ge=0.0, le=5.0, description="sample the cells between vertically adjacent pixels of one horizontal "
        "surface up to this far apart (far tops and floor seen at a grazing angle); 0 = off"
    )
    min_points: int = Field(1, ge=1, description="points a cell needs in the band to become an obstacle")
    categories: tuple[str, ...] = Field(
        (), description="category channels; empty = the environment's non-structural categories "
        "(else the segmenter's, at the first update)"
    )

    @model_validator(mode="after")
    def _positive_shape(self) -> VoxelParams:
        if min(self.shape) < 8 or max(self.shape) > 8192:
            raise ValueError(f"shape must be between 8 and 8192 cells per side, got {self.shape}")
        return self


class AsmParams(BaseModel):
    """Params of the ``asm`` map renderer (the paper's eq. 3: G_t = R(A(K_dila(M_t), I)))."""

    model_config = _CONFIG

    dilation_m: float = Field(0.1, ge=0.0, le=2.0, description="obstacle dilation δ in metres")
    window_m: float = Field(12.0, gt=0.5, le=200.0, description="side of the rendered square, centred on the agent")
    image_px: int = Field(480, ge=64, le=4096, description="side of the map image in pixels")
    heading_normalization: bool = Field(
        True, description="rotate so the agent's heading points up (False: world +y up, the ablation)"
    )
    trajectory: bool = Field(True, description="draw the agent's past trajectory")
    legend: bool = Field(True, description="add a legend panel (category colours) right of the map")
    legend_width_px: int = Field(150, ge=40, le=1000, description="width of the legend panel")
    max_labels: int = Field(24, ge=0, le=500, description="at most this many region labels (focus first)")
    min_region_cells: int = Field(2, ge=1, description="smallest labelled region, in map cells")
    focus_only: bool = Field(
        False, description="Object Filtering: draw only the focus categories (task-critical entities)"
    )
    coarse_categories: tuple[str, ...] = Field(
        (), description="receptacles and furniture; finer categories win a cell over them; "
        "empty = the environment's large categories"
    )
    layout_iterations: int = Field(20, ge=0, le=2000, description="force-directed label layout iterations")
