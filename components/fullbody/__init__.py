"""The paper's full-body model: a free-floating tree of 36 actuated DOF for motion analysis.

Parameters from de Leva's tables (:mod:`.parameters`), a Pinocchio model with the markers of
a YAML map (:mod:`.model`, :mod:`.markermap`), least-squares reconstruction over the whole
tree (:mod:`.reconstruction`), the inertial − gravity wrench at O, the angular momentum about
the CoM and the CoM (:mod:`.dynamics`), and the comparison with the 3-R analysis
(:mod:`.analysis`).
"""
