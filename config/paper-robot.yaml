# The robot of Durdevic & Yang 2013 (../shared/seeds/000_*.txt), nomenclature values, with every
# reinterpretation next to the value. SI units; the unit is in each key's name.
# A robot's file: all that balancerd reads (balancerd --check-config FILE checks it). What the
# simulator and the lab add (power stage, sensor models, the run, the VESC firmware) is in
# simulation.yaml beside it. Every key is required and every number has a range.

robot:                           # the paper's nomenclature, the controllers' and estimators' model
  body_mass_kg: 2.150            # mp
  com_height_m: 0.06             # lg, pivot (axle) to centre of gravity
  body_inertia_kgm2: 0.211527    # Jp, taken about the centre of gravity: eq. 1 adds mp*lg^2 to it.
                                 # Large for a 2.15 kg body (radius of gyration 0.31 m); kept as
                                 # printed. It makes the open-loop pendulum slow (pole 2.36 rad/s).
  wheel_mass_kg: 0.055           # mw, per wheel
  wheel_radius_m: 0.05           # printed rw = 0.1: read as the DIAMETER. Jw = 0.000057 with
                                 # mw = 0.055 is a disc of radius 0.046 m; r = 0.1 would need 5x Jw.
  wheel_inertia_kgm2: 0.000057   # Jw, per wheel
  motor_count: 2                 # two MicroMotors E192, driven alike (planar model)
  armature_resistance_ohm: 3.45  # Ra
  armature_inductance_H: 0.004658  # La = 4.658 mH
  back_emf_V_s_per_rad: 0.026    # Ke (printed unit "sec/rad": V*s/rad), motor side
  torque_constant_Nm_per_A: 0.026  # Kt, motor side (equal to Ke in SI, as it must be)
  viscous_friction_Nm_s_per_rad: 0.0000226  # b (printed unit "Nm"), on the motor shaft
  rotor_inertia_at_wheel_kgm2: 0.001401     # Jm, read as the rotor inertia reflected through the
                                 # gear (Jm/18^2 = 4.3e-6 kg m^2 on the rotor, usual for this motor
                                 # size; 0.0014 on the rotor would give a 7 s mechanical time constant)
  gear_ratio: 18                 # 1:18
  backlash_gap_motor_rad: 0.366  # 2*alpha, motor side (paper: ~22 deg motor side; 0.366 rad =
                                 # 21 deg, i.e. 1.17 deg at the wheel against the measured ~1.3 deg)
  # Not in the paper: the shaft of the sandwich model (eq. 3-7). Modelling choice: the drivetrain's
  # contact-mode mode IS the structural resonance the paper measured near 35 Hz (Fig. 10). With the
  # rotor (n*Jm at the wheel) against wheels and body, ks = J_red*(2*pi*35 Hz)^2 = 88 Nm/rad for
  # both drives, 44 per drive; tests/sim/test_robot_model.cpp checks the linearised model's
  # frequency.
  shaft_stiffness_Nm_per_rad: 44.0   # ks per drive, wheel side
  shaft_damping_Nm_s_per_rad: 0.0175 # cs per drive, wheel side: damping ratio ~0.05 (assumed,
                                     # a lightly damped plastic gear train)
  imu_height_m: 0.10             # assumed mounting height of the IMU above the axle
  gravity_mps2: 9.81             # g

estimation:                      # the tilt and wheel estimates the controllers get (sec. IV.D)
  tilt_filter: kalman            # kalman | complementary
  kalman:                        # tilt and gyro bias from the gyro (predict) and the accelerometer
    gyro_noise_rad_s: 0.0066     # the gyro's white noise: one sample's standard deviation
    bias_random_walk_rad_s2: 0.0001  # the gyro bias's drift, standard deviation per sqrt(s)
    accel_tilt_noise_rad: 0.05   # covers the accelerometer's motion-induced error too
    initial_bias_std_rad_s: 0.05 # the bias is unknown at start to about this
    accel_gate_mps2: 0.5         # skip the correction while | |f| - g | > 0.5 m/s^2 (body accelerating)
  complementary_time_constant_s: 0.5  # tilt_filter: complementary: gyro above 1/(2*pi*0.5 s) = 0.3 Hz
  encoder_bandwidth_rad_s: 150.0 # tracking observer, 24 Hz
  motion_compensation_filter_s: 0.01  # remove the IMU's own acceleration (0 = off)
  backlash_reversal_hysteresis_rad: 0.0246  # 2 encoder steps back from the furthest angle = reversal
  load_observer:                 # load-lqr's tilt and wheel, from the load side of the gear: the axle
                                 # momentum of body + wheels + rotors, which the motor's free swing in
                                 # the gap cannot move (estimation/load_observer.hpp)
    momentum_bandwidth_rad_s: 1.0  # the momentum follows the encoder's value this fast (0.16 Hz):
                                 # slow, so the rotor's 30 Hz motion stays out of the wheel speed
    wheel_bandwidth_rad_s: 2.0   # the wheel angle follows the encoder's this fast

control:                         # the laws and their gains (the LQR is designed from robot:)
  period_s: 0.001                # 1 kHz
  voltage_limit_V: 12.0          # umax of eq. 10 and the limit of every law
  lqr:                           # Bryson's rule: 1/max^2 for tilt, rate, wheel, wheel rate, volts
    tilt_weight: 400.0           # 0.05 rad
    tilt_rate_weight: 4.0        # 0.5 rad/s
    wheel_weight: 1.0            # 1 rad
    wheel_rate_weight: 0.04      # 5 rad/s
    voltage_weight: 0.0278       # 6 V
  pid:                           # the paper's benchmark: PID on the tilt, plus a wheel-speed term
    kp_V_per_rad: 380.0          # about the LQR tilt gain (383), so the comparison is of
    ki_V_per_rad_s: 100.0        # structure, not of aggressiveness; the integral removes the
    kd_V_s_per_rad: 150.0        # tilt offset; kd about the LQR tilt-rate gain (154)
    derivative_filter_s: 0.005   # first-order filter on the derivative term (5 ms)
    wheel_rate_gain_V_s_per_rad: 7.0  # + 7 V per rad/s of wheel speed (the LQR has 7.3)
    wheel_gain_V_per_rad: 5.9    # + 5.9 V per rad of wheel travel (the LQR has 5.88): holds the place.
                                 # Not in the paper; without it the PID fell in every 30 s run
  backlash:                      # the P-controller while the gear crosses its gap
    u_max_V: 12.0                # eq. 10; theta_b_max = 2*alpha = robot.backlash_gap_motor_rad
  weighting:                     # the tilt-dependent mix of the two laws
    hb_rad: 0.17                 # eq. 11
    mb_rad: 0.6                  # eq. 11: the weight is 1 for |tilt| <= hb, 0 from mb, linear between

# balancerd and balancer-sim: the devices on the robot's bus and SPI.
# Bus budget at 1 Mbit/s, worst-case stuffing (docs/bus-budget.md): 2 duty commands at 1 kHz
# (EFF, 4 bytes, 120 bit) 24.0 %; IMU ARI + ACCS at 1 kHz (EFF, 8 bytes, 160 bit) 32.0 %;
# VESC STATUS at 100 Hz and STATUS_5 at 10 Hz for 2 VESCs 3.5 %; STATUS_4 at 10 Hz and the fault
# polls (request and answer, 10 Hz per VESC) 1.0 %: 60.5 % in all.
devices:
  can_interface: can0            # vcan0 in tests (balancerd --can)
  can_bitrate_bps: 1000000       # must be can_interface's: balancerd reads it (netlink) and refuses
                                 # another (docs/deploy.md); vcan has none
  motors:
    protocol: vesc               # VESC CAN (the only one): duty commands, STATUS frames
    left_controller_id: 1        # each VESC's controller id (VESC Tool: App Settings, General)
    right_controller_id: 2
    left_sign: 1                 # +duty drives the robot forward
    right_sign: -1               # mirrored on the other side
    status_timeout_s: 0.029      # no STATUS for more than 29 ms: stale, stop both motors (on the
                                 # bus within 3 of its periods, 30 ms, of its last STATUS)
    status1_rate_hz: 100         # VESC Tool: CAN status rate 1, STATUS (9)
    status4_rate_hz: 10          # CAN status rate 2, STATUS_4 (16): FET and motor temperatures;
    status5_rate_hz: 10          # and STATUS_5 (27): input voltage, tachometer. A reading older
                                 # than 3 of its periods is stale
    battery_min_V: 9.0           # each VESC's own reading of the 12 V Li-ion (3S) battery: below
    battery_max_V: 13.0          # 3.0 V/cell or above 4.33 V/cell is a fault
    fet_temp_max_C: 80           # FETs hotter than this (STATUS_4) is a fault; keep it below the
                                 # firmware's l_temp_fet_start (85 C in mcconf_default.h)
    fet_temp_min_C: -30          # colder than this is no robot's weather but a broken sensor (an
                                 # open NTC reads very cold, and then hides real heat): a fault too
    host_id: 254                 # balancerd's CAN id, the sender of its requests to the VESCs
    fault_poll_hz: 10            # each VESC's fault code (COMM_GET_VALUES_SELECTIVE) this often;
                                 # no answer for 3 periods is a fault
  imu:
    source_address: 128          # 0x80, the Aceinna default
    rate_priority: 3             # ARI
    accel_priority: 2            # ACCS
    rate_hz: 1000                # both PGNs (an Aceinna at its 100 Hz default needs timeout_s >= 0.01)
    timeout_s: 0.004             # no ARI for 4 ms: stale, stop the motors (stops on the bus within 5 ms)
    forward_sign: 1              # longitudinal (Y) points forward
    up_sign: 1                   # vertical (Z) points up the body
    pitch_rate_sign: 1           # tilt rate = sign * the IMU's pitch rate
  encoder:                       # AS5047P on the left motor's shaft
    spi: spidev                  # spidev | socket (balancer-sim; balancerd --spi-socket)
    spidev_device: /dev/spidev0.0  # with spi: spidev (group balancer by the package's udev rule)
    spi_speed_hz: 4000000        # the AS5047P takes up to 10 MHz
    spi_bits_per_word: 8         # 16-bit frames as two bytes (SPI mode 1)
    socket_path: /run/balancer/encoder.sock  # with spi: socket: balancer-sim's encoder
    sign: 1                      # motor angle (the model's, motor side) = sign * encoder angle
    max_consecutive_failures: 3  # this many bad replies (parity, EF, stuck) in a row: stale

rt:                              # balancerd's loop: priority, CPU, memory, states and limits
  scheduling: fifo               # fifo on the robot; other on a development machine (no RT)
  priority: 80                   # SCHED_FIFO priority (1..99; the unit allows up to 95)
  cpu: 1                         # -1: no affinity
  lock_memory: true              # mlockall and no heap trimming: no page fault in the loop
  stack_prefault_bytes: 524288   # the loop's stack touched at start (512 KiB)
  cpu_dma_latency_us: 0          # held on /dev/cpu_dma_latency while the loop runs: the
                                 # CPUs wake at once (as cyclictest holds it); -1: not held
  controller: weighted           # lqr | pid | switching | weighted | load-lqr
  fall_tilt_rad: 0.8             # beyond this balancerd stops the motors and reports a fall
  estimator_warmup_s: 1.0        # all devices fresh, zero duty, filters converging, then balance
  fault_resume_s: 0.1            # stale for at most this while balancing: resume when fresh again
                                 # and upright; any longer fault needs an arm command (or a restart)
  start_tilt_rad: 0.15           # after the warm-up, balancing starts only this close to upright
  resume_tilt_rad: 0.2           # a short fault resumes only this close to upright,
  resume_settle_s: 0.01          # after every device has been fresh again this long (the
                                 # estimator catches up, stops meanwhile; the controller restarts)
  resume_min_balancing_s: 1.0    # and only if balancing had lasted this long: a device that
                                 # flaps faults for good
  arm_timeout_s: 30              # an arm (or an armed start) that has not led to balancing this
                                 # long (devices stale, robot not upright) disarms: no robot drives
                                 # off long after it was armed. 0: never
  latch_file: /run/balancer/abnormal-exit  # left by a run that did not end cleanly: the next
                                 # start is disarmed until armed (or balancerd --clear-latch)
  record: ""                     # an absolute path: every frame received and sent, in can-utils'
                                 # log format, and FILE.companion for balancer-lab replay
                                 # (balancerd --record FILE overrides it); "": no recording
  watchdog_progress: 0.5         # under systemd's WatchdogSec=: the keep-alive only while the loop
                                 # runs at least half its cycles (a starved loop is restarted)
  clock: wall                    # wall on a robot; simulation only for a lockstep run against
                                 # balancer-sim --lockstep (config/lockstep.yaml and --sim-time)

telemetry:                       # DDS (Cyclone): rt/balancer/state, diagnostics, events, command
  enabled: true                  # false: no DDS at all (no telemetry, no commands)
  domain_id: 0                   # the DDS domain (ROS_DOMAIN_ID)
  cyclone_config: ../dds_idl/cyclonedds-loopback.xml  # relative to this file; "" = CYCLONEDDS_URI.
                                 # Loopback only: tests and the demo. On a robot, the fleet's file.
  security: plain                # dds: DDS Security on every topic (authentication, access control,
                                 # encryption) with balancerd's identity in `enclave`; plain: none,
                                 # and balancerd warns when it takes commands (docs/security.md)
  enclave: ""                    # with security: dds: balancerd's enclave folder (made by
                                 # scripts/make-keystore; relative to this file)
  state_decimation: 1            # publish every Nth cycle's state (1: 1 kHz)
  diagnostics_rate_hz: 10        # rt/balancer/diagnostics: counters, ages, health
  publisher_priority: 10         # SCHED_FIFO 10 (below the loop's 80): other programs cannot starve it
  commands:                      # rt/balancer/command, validated
    enabled: false               # accept rt/balancer/command (arm, disarm, estop, controller)
    start_armed: true            # false: stay disarmed until an arm command
