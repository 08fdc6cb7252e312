"""Redundancy resolution by successive null-space projection (Eq.SNP.1-3): weighted
pseudo-inverses B_i, exact projectors from a truncated-SVD pseudo-inverse, and the whole-body
inverse kinematics of a contact target over q = [p_IB, rpy, eta, p_S0S1].

Imports numpy, geometry, arm and params only (plain arrays in: a perception ``ContactTarget``
gives p_IE_d and the tool axis -n through ``end_effector_pose``).
"""

from aersom_twin.control.redundancy._snp import (
    RedundancyConfig,
    Task,
    WholeBodySolution,
    default_eta,
    end_effector_fk,
    resolve_whole_body,
    snp_velocity,
    task_jacobians,
    truncated_pinv,
    weighted_pinv,
)

__all__ = [
    "RedundancyConfig",
    "Task",
    "WholeBodySolution",
    "default_eta",
    "end_effector_fk",
    "resolve_whole_body",
    "snp_velocity",
    "task_jacobians",
    "truncated_pinv",
    "weighted_pinv",
]
