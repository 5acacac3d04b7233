# UMLM parameters, ROS 2 params-file format (`--ros-args --params-file config/umlm.yaml`).
#
# SI units throughout (REP-103: m, rad, N, N*m, kg). Where the paper gives a value, it is
# converted here ONCE and the comment cites the paper's number and unit; the conversion is
# checked against the paper in test/model/test_parameters.py. Values marked "assumption" are
# not in the paper: docs/model.md says how each was chosen. Ranges and descriptions live in
# umlm_ros/model/parameters.py (one place for loader, validation and ROS descriptors).
/**:
  ros__parameters:
    arm:
      l0: 0.397                  # Table 1: 397 mm
      l1: 0.181                  # Table 1: 181 mm
      l2: 0.130                  # Table 1: 130 mm
      l3: 0.180                  # Table 1: 180 mm
      l4: 0.160                  # Table 1: 160 mm
      l5: 0.058                  # Table 1: 58 mm
      l7: 0.200                  # assumption: 200 mm (paper gives none)
      l8: 0.200                  # assumption: 200 mm (paper gives none)
      theta4_left_stop: 0.6108652381980153    # assumption: 35 deg (topology-1 lock)
      theta4_right_stop: 0.47123889803846897  # assumption: 27 deg (docs/model.md; toggle at 9.27 deg)

    gripper_input:
      l9_open: 0.09907            # assumption: 99.07 mm
      l10: 0.02914                # assumption: 29.14 mm
      l11: 0.086                  # assumption: 86 mm
      l12: 0.030                  # assumption: 30 mm
      alpha: -0.3097959422289935 # assumption: -17.75 deg
      l13: 0.054                  # assumption: 54 mm
      l14: 0.03461                # assumption: 34.61 mm
      l15: 0.07926                # assumption: 79.26 mm
      l17: 0.07126                # assumption: 71.26 mm
      theta10: 0.9456193887305278  # assumption: 54.18 deg

    finger:
      l18: 0.0383                # Sec. 5: 38.3 mm
      l19: 0.030                 # Sec. 5: 30 mm
      l20: 0.025                 # assumption: 25 mm
      l23: 0.049                 # assumption: 49 mm
      l24: 0.0205                # Sec. 5: 20.5 mm
      distal_link_angle: 1.3962634015954636  # assumption: 80 deg (gives l25 by Eq. 26)
      alpha_max: 1.0471975511965976          # assumption: 60 deg
      phalanx_width: 0.020       # assumption: 20 mm along the arm (docs/simulation.md)
      phalanx_thickness: 0.010   # assumption: 10 mm in the finger plane

    # The paper's PSO design vector x = (l16, l21, l22, k1, k2, tau_s1, tau_s2), Table 2.
    gripper_group: B
    gripper_groups:
      A:                         # Table 2, group A (worst)
        l16: 0.02678             # 26.78 mm
        l21: 0.015               # 15.00 mm
        l22: 0.01335             # 13.35 mm
        k1: 0.0121               # 12.1 N mm/rad
        k2: 0.5256               # 525.6 N mm/rad
        tau_s1: 0.18656          # 186.56 N mm
        tau_s2: 0.19943          # 199.43 N mm
      B:                         # Table 2, group B (best); k1, k2 also in Table 1
        l16: 0.02802             # 28.02 mm
        l21: 0.015               # 15.00 mm
        l22: 0.01358             # 13.58 mm
        k1: 0.3465               # 346.5 N mm/rad
        k2: 0.7941               # 794.1 N mm/rad
        tau_s1: 0.18443          # 184.43 N mm
        tau_s2: 0.19629          # 196.29 N mm

    dynamics:
      slider_spring_stiffness: 4200.0   # Table 1: 4.2 N/mm
      motor_power: 120.0                # Table 1: 120 W
      system_mass: 44.5                 # Table 1: 44.5 kg
      static_friction: 0.2              # Table 1: 0.2
      dynamic_friction: 0.1             # Table 1: 0.1
      contact_force_exponent: 1.5       # Table 1: 1.50 (Adams contact; the paper says "mm")
      slider_compression_torque: 12.6   # Table 1: 12.6 N m
      lift_torque: 30.5                 # Table 1: 30.5 N m

    objects:
      sphere_diameter: 0.100     # Table 1: 100 mm
      sphere_mass: 0.52          # Table 1: 0.52 kg (Sec. 6 says 0.524 kg)
      cylinder_diameter: 0.100   # Table 1: 100 mm
      cylinder_length: 0.600     # Sec. 6: 600 mm
      cylinder_mass: 4.94        # Table 1: 4.94 kg
      prism_side: 0.064          # Table 1: 64 mm
      prism_mass: 0.95           # Table 1: 0.95 kg (Sec. 6 says 0.9 kg)
      irregular_mass: 0.65       # Table 1: 0.65 kg
      prism_length: 0.100        # assumption: 100 mm (the paper gives only the 64 mm side)
      irregular_size: 0.090      # assumption: 90 mm across (the paper gives only its mass)

    # Offsets of the planner's Eqs. 27-29 (the paper gives no values) and the vehicle's travel.
    vehicle:
      h_base: 0.30               # assumption: joint A 300 mm above the ground (deck + base)
      x_ofs: 0.0                 # assumption: the vehicle origin lies vertically below G
      l_ofs: 0.0                 # assumption: the palm centre O3 is at the bell-crank pivot
      travel_min: -2.5           # assumption: vehicle origin from -2.5 m ...
      travel_max: 2.5            # ... to +2.5 m along world x (the ground plane is +-3 m)
