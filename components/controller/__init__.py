"""Sit-to-stand controllers: the paper's hierarchical QP law and a PD baseline, as FMUs."""

from components.controller.pd_controller import build_pd_controller, pd_controller_spec
from components.controller.qp_controller import build_qp_controller, make_step, qp_controller_spec
from components.controller.qp_law import QpLaw

__all__ = ["QpLaw", "build_pd_controller", "build_qp_controller", "make_step", "pd_controller_spec",
           "qp_controller_spec"]
