# Gripper group 'pso_robust' written by optimize_gripper: objective robust = 150.289
# (seed 0, 1000 particles, 100 generations). SI units.
# Use: --params-file config/umlm.yaml --params-file pso_robust.yaml -p gripper_group:=pso_robust
/**:
  ros__parameters:
    gripper_groups:
      pso_robust:
        l16: 0.029999998587245395
        l21: 0.013724464655956982
        l22: 0.01
        k1: 0.09144746750255886
        k2: 0.01
        tau_s1: 0.19999965979039197
        tau_s2: 0.1829381316708785
