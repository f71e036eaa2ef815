"""Blueprints: the viewer layouts sent with a recording (map views, curves, paper figures).

Camera fitting: Rerun has no "fit to bounds" for a blueprint's 3D eye and no way to set its
field of view (EyeControls3D takes position, look_target, eye_up, kind, speed, tracking and
spin), and the viewer draws every 3D eye with a 55 degree vertical field of view. So the camera
height is computed here from the map's extent and the aspect ratio (width / height) its view
will have in the notebook viewer.
"""

from __future__ import annotations

import math

import rerun.blueprint as rrb

from explore_kit.show.recording.entities import MapExtent, clean_root, entity

BLUEPRINT_NAMES = ("default", "side_by_side", "fig5", "fig6", "fig7")

CURVE_GROUPS = (
    ("Episode steps", ("steps",)),
    ("Returns", ("return_extrinsic", "return_intrinsic")),
    ("Mean intrinsic reward", ("mean_intrinsic",)),
    ("Explored area [m²]", ("coverage_m2",)),
    ("Explored fraction", ("coverage",)),
    ("Epsilon", ("epsilon",)),
    ("Losses", ("loss_q", "loss_forward")),
)

VIEW_FOV_Y_RAD = math.radians(55.0)
"""Vertical field of view of Rerun's 3D view camera (fixed by the viewer) [rad]."""
FIT_MARGIN = 1.25
"""The fitted map spans 1 / FIT_MARGIN (80 %) of the view along its tighter direction."""
NOTEBOOK_VIEWER_PX = (640, 480)
"""Default size of `rerun.notebook.Viewer` (width, height) [px]; blueprints are laid out for it."""
_VIEWER_CHROME_PX = 70   # top bar (~38 px) and the folded time panel (~30 px) [px]
_VIEW_TITLE_PX = 25      # title bar of each view [px]


def camera_height_m(extent: MapExtent, aspect: float = 1.0, margin: float = FIT_MARGIN) -> float:
    """Height above the map [m] at which a camera looking straight down shows all of it.

    `aspect` is the view's width / height. Seen from height h, the view spans
    2 h tan(fov_y / 2) vertically and `aspect` times that horizontally; both must hold the
    map's extent times `margin`. A view wider than `aspect` still shows the whole map.
    """
    if aspect <= 0 or margin <= 0:
        raise ValueError(f"aspect and margin must be positive, got {aspect!r} and {margin!r}.")
    needed_m = margin * max(extent.height_m, extent.width_m / aspect)
    return needed_m / (2.0 * math.tan(VIEW_FOV_Y_RAD / 2.0))


def _view_aspect(width_share: float, height_share: float, viewer_px=None) -> float:
    """Width / height of a view taking these shares of a notebook viewer of `viewer_px`.

    `viewer_px` (width, height) [px] defaults to NOTEBOOK_VIEWER_PX; "auto" or None entries
    fall back to it too (an "auto" width is at least as wide in a usual notebook).
    """
    default_w, default_h = NOTEBOOK_VIEWER_PX
    width, height = viewer_px if viewer_px is not None else (None, None)
    width = width if isinstance(width, (int, float)) and width > 0 else default_w
    height = height if isinstance(height, (int, float)) and height > 0 else default_h
    view_w = width * width_share
    view_h = max((height - _VIEWER_CHROME_PX) * height_share - _VIEW_TITLE_PX, 40.0)
    return view_w / view_h


def map_view(root: str = "", extent: MapExtent | None = None, name: str | None = None,
             aspect: float = 1.0):
    """Top-down 3D view of one root's world: map, explored cells, path, scan and robot.

    With `extent` the camera starts above the map centre, looking down with y up, high enough
    to show the whole map with a margin in a view of width / height `aspect` or wider (see
    `camera_height_m`).
    """
    root = clean_root(root)
    eye = None
    if extent is not None:
        cx, cy = extent.center_m
        height_m = camera_height_m(extent, aspect)
        eye = rrb.EyeControls3D(position=(cx, cy, height_m), look_target=(cx, cy, 0.0),
                                eye_up=(0.0, 1.0, 0.0), kind=rrb.Eye3DKind.Orbital)
    return rrb.Spatial3DView(origin=entity(root, "world"), name=name or f"{root or 'world'} map",
                             eye_controls=eye, line_grid=rrb.LineGrid3D(visible=True, spacing=1.0))


def ranges_view(root: str = ""):
    """The 200 LiDAR ranges of the current step as the network sees them (in [0, 1])."""
    root = clean_root(root)
    return rrb.BarChartView(origin=entity(root, "scan/ranges"), name=f"{root or 'LiDAR'} ranges")


def curves_view(title: str, keys, roots) -> rrb.TimeSeriesView:
    """One time-series view of `curves/<key>` for every key and root."""
    contents = [entity(clean_root(r), f"curves/{k}") for r in roots for k in keys]
    return rrb.TimeSeriesView(origin="/", contents=contents, name=title)


def rewards_view(roots) -> rrb.TimeSeriesView:
    """Per-step rewards of every root."""
    contents = [entity(clean_root(r), f"rewards/{k}") for r in roots for k in ("extrinsic", "intrinsic")]
    return rrb.TimeSeriesView(origin="/", contents=contents, name="Reward per step")


def _panels(timeline: str) -> list:
    """Side panels and the time panel folded (notebook cells are small); time on `timeline`."""
    return [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(timeline=timeline, state="collapsed")]


def default_blueprint(roots=("",), extents: dict | None = None, occ_map=None,
                      viewer_px=None) -> rrb.Blueprint:
    """Map view(s) with ranges, per-step rewards and the per-episode curves in tabs.

    `extents` maps root -> MapExtent (the Recorder passes them); `occ_map` places the camera
    for every root at once. The cameras fit the whole map in a notebook viewer of
    `viewer_px` (width, height) [px], by default Rerun's 640 x 480. The time panel starts on
    `total_step`, to replay the run.
    """
    roots = tuple(clean_root(r) for r in roots) or ("",)
    extents = _extents_for(roots, extents, occ_map)
    aspect = _view_aspect(3 / 5 / len(roots), 1.0, viewer_px)  # maps: 3/5 of the width
    maps = rrb.Horizontal(*[map_view(r, extents.get(r), aspect=aspect) for r in roots])
    side = rrb.Vertical(
        rrb.Horizontal(*[ranges_view(r) for r in roots]),
        rrb.Tabs(rewards_view(roots), *[curves_view(t, k, roots) for t, k in CURVE_GROUPS]),
    )
    return rrb.Blueprint(rrb.Horizontal(maps, side, column_shares=[3, 2]), *_panels("total_step"))


FIGURES = {
    5: ("Fig. 5: intrinsic reward per training episode (Map-1)",
        (("Intrinsic return per episode", ("return_intrinsic",)),
         ("Mean intrinsic reward per step", ("mean_intrinsic",))), ("curiosity",)),
    6: ("Fig. 6: training episode steps (Map-1)",
        (("Training episode steps", ("steps",)),), ("curiosity", "extrinsic")),
    7: ("Fig. 7: test episode steps (Map-2)",
        (("Test episode steps", ("steps",)),), ("curiosity", "extrinsic")),
}
"""Paper figure -> (title, (view title, curve keys) pairs, default roots)."""


def figure_blueprint(fig: int, roots=None) -> rrb.Blueprint:
    """Time-series views of a paper figure against the `episode` timeline.

    5: intrinsic reward over training episodes (root "curiosity");
    6: training episode steps, both reward formulations (roots "curiosity", "extrinsic");
    7: test episode steps, both policies. `roots` overrides the figure's default roots.
    """
    if fig not in FIGURES:
        raise ValueError(f"fig must be one of {sorted(FIGURES)} (paper figures), got {fig!r}.")
    title, groups, default_roots = FIGURES[fig]
    roots = tuple(roots) if roots is not None else default_roots
    views = [curves_view(view_title, keys, roots) for view_title, keys in groups]
    return rrb.Blueprint(rrb.Vertical(*views, name=title), *_panels("episode"))


def side_by_side_blueprint(roots=("curiosity", "extrinsic"), extents: dict | None = None,
                           occ_map=None, viewer_px=None) -> rrb.Blueprint:
    """Both policies on one map, side by side: map and ranges per root, Fig. 7 and explored
    area below. The cameras fit the whole map in a notebook viewer of `viewer_px` (width,
    height) [px], by default 640 x 480. The time panel starts on `episode` (each episode's
    end state)."""
    roots = tuple(clean_root(r) for r in roots)
    extents = _extents_for(roots, extents, occ_map)
    aspect = _view_aspect(1 / max(len(roots), 1), 3 / 4 * 4 / 5, viewer_px)
    columns = [rrb.Vertical(map_view(r, extents.get(r), aspect=aspect), ranges_view(r),
                            row_shares=[4, 1])
               for r in roots]
    curves = rrb.Horizontal(curves_view("Test episode steps (Fig. 7)", ("steps",), roots),
                            curves_view("Explored area [m²]", ("coverage_m2",), roots))
    return rrb.Blueprint(rrb.Vertical(rrb.Horizontal(*columns), curves, row_shares=[3, 1]),
                         *_panels("episode"))


def named_blueprint(name: str, roots, extents: dict | None = None, viewer_px=None) -> rrb.Blueprint:
    """The blueprint called `name` ("default", "side_by_side", "fig5", "fig6", "fig7").

    `viewer_px` (width, height) [px] of the notebook viewer lets the map cameras fit it.
    """
    if name == "default":
        return default_blueprint(roots, extents, viewer_px=viewer_px)
    if name == "side_by_side":
        named = tuple(r for r in roots if r)
        return side_by_side_blueprint(named if len(named) >= 2 else ("curiosity", "extrinsic"),
                                      extents, viewer_px=viewer_px)
    if name in ("fig5", "fig6", "fig7"):
        named = tuple(r for r in roots if r)
        return figure_blueprint(int(name[3]), named or None)
    raise ValueError(f"blueprint must be one of {', '.join(BLUEPRINT_NAMES)}, got {name!r}.")


def _extents_for(roots, extents: dict | None, occ_map) -> dict:
    """root -> MapExtent from the given dict, or the same map for every root."""
    if occ_map is not None:
        return {r: MapExtent.of(occ_map) for r in roots}
    return dict(extents or {})


