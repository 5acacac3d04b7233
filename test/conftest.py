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

# Property tests: the same fixed, derandomized examples on every machine and every run, so that
# `make test` gives one verdict everywhere. Random hunting for new counterexamples is opt-in:
# `make test-thorough` (pytest --hypothesis-profile thorough): 5000 random examples a property.
from hypothesis import settings  # noqa: E402

settings.register_profile('derandomized', derandomize=True, deadline=None, print_blob=True,
                          max_examples=200)
settings.register_profile('thorough', derandomize=False, deadline=None, print_blob=True,
                          max_examples=5000)
settings.load_profile('derandomized')

import importlib.util  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture(scope='session')
def load_script():
    """Load a script of bench/ or design/ (a path) as a module named after its file.

    The module stays in ``sys.modules`` for the session, where its dataclasses look it up.
    """
    loaded = []

    def load(path: Path):
        spec = importlib.util.spec_from_file_location(Path(path).stem, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        loaded.append(spec.name)
        spec.loader.exec_module(module)
        return module

    yield load
    for name in loaded:
        sys.modules.pop(name, None)
