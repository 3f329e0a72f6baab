# What balancer-sim and balancer-lab add to a robot's file (paper-robot.yaml beside it): the
# paper's power stage and sensors as models, the run the lab makes, and the VESC firmware
# behaviour that balancer-sim plays. balancerd never reads this file. Choose another with
# --sim-config FILE.

power_stage:
  battery_V: 12.0                # 12 V Li-ion
  pwm_bits: 8                    # PIC32 8-bit PWM into the VNH2SP30 H-bridges (sign = direction)
  adc_bits: 10                   # PIC32 10-bit ADC reads the battery for duty = u / V_battery
  adc_full_scale_V: 15.0         # battery voltage at the top ADC code (divider; assumed)

sensors:
  accel_noise_std_mps2: 0.04     # ADXL345 ~4 mg rms at 100-800 Hz output rate
  accel_bias_x_mps2: 0.05        # residual zero-g offset after calibration (assumed)
  accel_bias_z_mps2: -0.08
  accel_lsb_mps2: 0.0383         # 3.9 mg/LSB, full-resolution mode
  accel_range_mps2: 19.62        # +-2 g
  gyro_noise_std_rad_s: 0.0066   # ITG-3200 0.38 deg/s rms
  gyro_bias_rad_s: 0.02          # zero-rate offset left after calibration (assumed)
  gyro_lsb_rad_s: 0.0012141      # 1/14.375 deg/s per LSB
  gyro_range_rad_s: 34.9         # +-2000 deg/s
  encoder_counts_per_turn: 512   # AM512B, on the motor shaft

simulation:
  backlash_model: sandwich       # none | hysteresis | sandwich: the plant the lab runs
  physics_rate_hz: 20000         # RK4; see docs/results.md for the half-step check
  duration_s: 10.0
  initial_tilt_rad: 0.1
  estimator_warmup_s: 1.0        # held still at the initial tilt, motors off, before control starts
  steady_start_s: 2.0            # metrics (p2p, rms, FFT) use t >= this
  fall_tilt_rad: 1.0             # |tilt| beyond this counts as fallen and ends the run
  seed: 1
  disturbance:                   # pushes on the body, the same sequence for every controller
    first_push_s: 3.0
    mean_interval_s: 2.0
    torque_std_Nm: 0.3
    push_duration_s: 0.05

vesc:                            # the firmware behaviour balancer-sim plays
  firmware_timeout_s: 1.0        # APPCONF_TIMEOUT_MSEC default: no command for 1 s, it lets go
