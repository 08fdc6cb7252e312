"""Perception: point-cloud I/O and filtering, the synthetic RealSense D435i depth camera, NURBS
surfaces (Eq.PointCloud.1-2) and their least-squares fit, camera -> inertial frames
(Eq.PointCloud.3-4), contact targets and picking, the procedural wind-turbine blade.

May import numpy, scipy, open3d, trimesh, ``aersom_twin.geometry`` and ``aersom_twin.params``;
never mujoco, never the sim. Heavy libraries (open3d, trimesh) are imported inside the functions
that need them.

Typical use (the dashboard's path)::

    cloud = load_cloud("web_assets/clouds/blade_d435i.ply")        # or PointCloud.from_array(X)
    kept, report = filter_cloud(cloud)                             # FilterReport: in / removed / kept
    fit = fit_surface(kept.points, progress=cb)                    # FitResult: surface + FitReport
    V, F, _ = fit.surface.tessellate()                             # mesh in the cloud's frame
    picker = SurfacePicker(fit.surface, p_IC, R_IC)                # rays in I
    hit = picker.pick(origin_I, direction_I)                       # PickHit or None
    target = contact_target_at(fit.surface, hit.uv, p_IC, R_IC)
    p_IE_d, R_IE_d = target.end_effector_pose(depth_m=0.01)
"""

from aersom_twin.perception._errors import CloudError, SurfaceError
from aersom_twin.perception._fit import FitConfig, FitReport, FitResult, fit_surface, validate_points
from aersom_twin.perception._nurbs import NurbsSurface, SurfaceFrame, bspline_surface, clamped_uniform_knots

__all__ = [
    "CloudError",
    "FitConfig",
    "FitReport",
    "FitResult",
    "NurbsSurface",
    "SurfaceError",
    "SurfaceFrame",
    "bspline_surface",
    "clamped_uniform_knots",
    "fit_surface",
    "validate_points",
]
