"""Session-wide test setup.

Runs at import, before any test module imports rclpy, so every node created in this session
(in-process or in a child process, which inherits ``os.environ``) uses a random DDS domain
confined to this host: parallel runs and other machines on the network cannot cross-talk.
"""

import os
import random

# Domains 1..101 keep clear of domain 0 (the default) and of the ports of the top domains.
os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# Property tests: random examples on a developer's machine (to find new counterexamples),
# a fixed, derandomized set in CI (so that a landing never depends on luck).
from hypothesis import settings  # noqa: E402

settings.register_profile('ci', derandomize=True, deadline=None, print_blob=True, max_examples=200)
settings.register_profile('dev', deadline=None, print_blob=True, max_examples=200)
# `pytest --hypothesis-profile thorough` for a long hunt before touching the solvers.
settings.register_profile('thorough', deadline=None, print_blob=True, max_examples=5000)
settings.load_profile('ci' if os.environ.get('CI') else 'dev')
