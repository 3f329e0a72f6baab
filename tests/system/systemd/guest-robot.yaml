# The guest's overlay on the installed /etc/balancer/robot.yaml (tests/system/systemd/guest-checks):
# the robot starts armed, so that a run that drives can be told from one that came back disarmed,
# and the staleness limits and the watchdog's progress are at their widest, as the emulator stalls
# for up to seconds.
devices:
  motors:
    status_timeout_s: 0.5
    status4_rate_hz: 1
    status5_rate_hz: 1
    fault_poll_hz: 1
  imu:
    timeout_s: 0.1
  encoder:
    max_consecutive_failures: 100
rt:
  fault_resume_s: 0.5
  watchdog_progress: 0.01        # the emulated loop misses up to ~13 % of its cycles and stalls
                                 # for seconds: any cycle in a look keeps it alive; the hog's has none
telemetry:
  commands:
    start_armed: true
