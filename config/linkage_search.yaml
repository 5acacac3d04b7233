# Gripper group 'linkage28' and its finger linkage, written by design/finger_linkage_search.py
# (seed 0, 300 particles, 150 generations; score 55.7333). SI units.
# It overrides finger: (l20, l23, distal_link_angle), shared by all groups: load it
# after config/umlm.yaml and only with its own group, e.g.
# load_parameters([default_config_path(), 'config/linkage_search.yaml'], gripper_group='linkage28')
/**:
  ros__parameters:
    finger:
      l20: 0.03821271009919094
      l23: 0.04677357334355978
      distal_link_angle: 1.2556597049821432
    gripper_groups:
      linkage28:
        l16: 0.03
        l21: 0.014995587898922736
        l22: 0.010011639448766067
        k1: 0.014880466298428813
        k2: 0.010153647359101146
        tau_s1: 0.09881675827255965
        tau_s2: 0.0776559411776932
