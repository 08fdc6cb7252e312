"""Perception: point-cloud I/O and filtering, the synthetic RealSense D435i depth camera, NURBS
surfaces (Eq.PointCloud.1-2) and their least-squares fit, camera -> inertial frames
(Eq.PointCloud.3-4), contact targets and picking, the procedural wind-turbine blade.

May import numpy, scipy, open3d, trimesh, ``aersom_twin.geometry`` and ``aersom_twin.params``;
never mujoco, never the sim. Heavy libraries (open3d, trimesh) are imported inside the functions
that need them.

Typical use (the dashboard's path)::

    cloud = load_cloud("web_assets/clouds/blade_d435i.ply")        # or PointCloud.from_array(X)
    kept, report = filter_cloud(cloud)                             # FilterReport: in / removed / kept
    fit = fit_cloud(kept, progress=cb)          # FitResult: surface (with the camera pose) + FitReport
    V_I, F = surface_mesh_I(fit.surface)                           # covered surface mesh in I
    picker = SurfacePicker(fit.surface)      # frame pose from the cloud; rays in I
    hit = picker.pick(origin_I, direction_I)                       # PickHit or None
    target = hit.target()                                          # or contact_targets_at(surface, uv)
    p_IE_d, R_IE_d = target.end_effector_pose(depth_m=0.01)
"""

from aersom_twin._lazy import lazy_exports

_EXPORTS = {  # submodule -> the names it defines, imported on first use
    "_bench": ("nurbs_fit_100k_cpu_s", "nurbs_fit_100k_s"),
    "_blade": ("blade_mesh", "blade_pose_I", "blade_trimesh", "naca4_section"),
    "_bspline": ("clamped_uniform_knots",),
    "_budget": ("ParseBudget",),
    "_camera": ("DepthCamera", "DepthCapture"),
    "_cloud": ("FilterConfig", "FilterReport", "PointCloud", "filter_cloud", "fit_cloud", "load_cloud",
        "save_ply"),
    "_contact": ("ContactTarget", "PickHit", "SurfacePicker", "contact_targets_at", "random_contact_targets",
        "surface_mesh_I"),
    "_errors": ("CloudError", "SurfaceError"),
    "_fit": ("FitConfig", "FitReport", "FitResult", "fit_surface", "validate_points"),
    "_frames": ("look_at", "points_to_camera", "points_to_inertial", "vectors_to_inertial"),
    "_nurbs": ("NurbsSurface", "SurfaceFrame", "bspline_surface"),
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = [
    "CloudError",
    "ContactTarget",
    "DepthCamera",
    "DepthCapture",
    "FilterConfig",
    "FilterReport",
    "ParseBudget",
    "PickHit",
    "PointCloud",
    "SurfacePicker",
    "blade_mesh",
    "blade_pose_I",
    "blade_trimesh",
    "contact_targets_at",
    "filter_cloud",
    "fit_cloud",
    "load_cloud",
    "look_at",
    "naca4_section",
    "nurbs_fit_100k_cpu_s",
    "nurbs_fit_100k_s",
    "points_to_camera",
    "points_to_inertial",
    "random_contact_targets",
    "save_ply",
    "surface_mesh_I",
    "vectors_to_inertial",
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
