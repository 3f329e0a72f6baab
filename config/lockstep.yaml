# An overlay for a lockstep run (CI, the demo in an emulated machine): balancerd's cycle follows
# balancer-sim's SYNC frames and its simulated time instead of the wall clock. Given after the
# robot's file, with --sim-time, never on a robot:
#   balancer-sim --config config/paper-robot.yaml --lockstep ...
#   balancerd --config config/paper-robot.yaml --config config/lockstep.yaml --sim-time ...
rt:
  clock: simulation
