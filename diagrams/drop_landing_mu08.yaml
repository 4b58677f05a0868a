# The drop landing (planner.drop_slope, on where mu > mu_plan): a late forward push on a floor with
# more friction than the plan counts on. Without the drop this push makes the gait run away
# (it falls at 3.3 s); with it the COM descends into the next landing and the new leg's
# collision takes the excess energy (docs/history.md, "The drop landing").
# Every field not written here keeps the default documented in lipwalk_drake/scenario.py and
# lipwalk_drake/control_config.py (each with the reason for its value).
name: drop_landing_mu08
description: >-
  Table 1 biped from Table 2, E_des = 0.5 J/kg, mu = 0.8, a 100 N forward push on the torso
  COM at t = 2.32 s (late in a step) for 0.1 s, drop landing on (slope 0.2), 8 s, point contact.
duration: 8.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
  contact_model: point
contact:
  mu: 0.8
pushes:
  - force_x: 100.0
    force_z: 0.0
    start: 2.32
    duration: 0.1
planner:
  e_des: 0.5
  height: 0.75
  drop_slope: 0.2
