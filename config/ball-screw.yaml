# The table of seed 001: a DC motor driving a table through a ball screw with backlash between
# nut and table. The seed names the structure (two-mass system, motor + lead screw + table) but
# gives no numbers: every value below is an assumption of a typical small machine axis, stated
# with its reasoning. Loaded by balancer-lab ball-screw (config/src/simulation_file.cpp, load_ball_screw).
motor:                           # a 24 V, ~100 W permanent-magnet DC servo motor (assumed)
  resistance_ohm: 1.0
  inductance_H: 0.002            # L/R = 2 ms
  torque_constant_Nm_per_A: 0.06
  back_emf_V_s_per_rad: 0.06     # = Kt in SI units
  rotor_inertia_kgm2: 3.0e-5
  viscous_Nm_s_per_rad: 1.0e-5
  supply_V: 24                   # the amplifier's limit
screw:                           # rolled steel ball screw, 16 mm, lead 5 mm (assumed)
  lead_m: 0.005
  diameter_m: 0.016              # inertia 1/2 m r^2 and axial stiffness E A / L from these
  length_m: 0.5                  # nut at the far end of a fixed-free screw: the softest case
  density_kg_per_m3: 7850        # steel
  youngs_modulus_Pa: 2.1e11      # steel
  contact_damping_ratio: 0.05    # of the nut-table mode, in contact
  backlash_m: 20.0e-6            # total gap between nut and table: a worn nut (10-50 um)
table:
  mass_kg: 20
  viscous_N_s_per_m: 100         # lubricated linear guides
measurement:
  period_s: 0.001                # the position loop's sample period
  substeps: 20                   # RK4 steps per period (the nut-table mode is near 360 Hz)
  scale_resolution_m: 1.0e-6     # a 1 um linear scale on the table
  noise_std_m: 0.0
