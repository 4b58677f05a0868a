# The paper's section 5 experiment with E_des = 0 J/kg (Figs 6, 7, 8).
# Every field not written here keeps the default documented in lipwalk_drake/scenario.py and
# lipwalk_drake/control_config.py (each with the reason for its value).
name: paper_edes0_hydroelastic
description: >-
  Table 1 biped from Table 2, H = 0.75 m, E_des = 0 J/kg, a 100 N horizontal push on the
  torso COM at t = 2.5 s for 0.1 s, 8 s, hydroelastic contact (compliant 1 cm foot spheres on a rigid ground).
duration: 8.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
  contact_model: hydroelastic
contact:
  mu: 0.4
pushes:
  - force_x: 100.0
    force_z: 0.0
    start: 2.5
    duration: 0.1
planner:
  e_des: 0.0
  height: 0.75
