# The bare plant from Table 2 driven by Drake's compiled joint PD holding the Table 2 joint
# angles (controller.mode: hold). Not walking: the robot tips forward and falls, as it must
# without foot placement. It is the reference for the speed benchmark and for diagram tests.
name: bare_plant_hold
description: Bare plant under a compiled joint PD (no walking controller); it falls forward.
duration: 2.0
controller:
  mode: hold
fall:
  stop_on_fall: false
