"""Keep the layers honest (house style): the model is pure maths, the simulator has no ROS.

- ``umlm_ros/model/``: stdlib, numpy, scipy, yaml, transitions (the phase machine's library) and
  ``umlm_ros.model`` only.
- ``umlm_ros/sim/``: no rclpy and no ROS interface packages (``*_msgs``, ``*_srvs``, ...).
- ``umlm_ros/nodes/`` and the rest may import anything.
"""

import ast
import sys
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1] / 'umlm_ros'

MODEL_ALLOWED_THIRD_PARTY = {'numpy', 'scipy', 'yaml', 'transitions'}
ROS_INTERFACE_SUFFIXES = ('_msgs', '_srvs', '_interfaces')


def imported_modules(source, module_name):
    """Absolute names of every module ``source`` imports, relative imports resolved.

    Also catches ``importlib.import_module('x')`` and ``__import__('x')`` with a literal name.
    """
    # The package a relative import starts from; for 'a.b.__init__' that is 'a.b' too.
    package_parts = module_name.split('.')[:-1]
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package_parts[: len(package_parts) - node.level + 1]
                names.append('.'.join(base + ([node.module] if node.module else [])))
            else:
                names.append(node.module)
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            func_name = getattr(func, 'attr', None) or getattr(func, 'id', None)
            first = node.args[0]
            if (
                func_name in {'import_module', '__import__'}
                and isinstance(first, ast.Constant)
                and isinstance(first.value, str)
            ):
                names.append(first.value)
    return names


def model_violation(name):
    """Why ``name`` may not be imported by the model layer, or None if it may."""
    top = name.split('.')[0]
    if top in sys.stdlib_module_names or top in MODEL_ALLOWED_THIRD_PARTY:
        return None
    if name == 'umlm_ros.model' or name.startswith('umlm_ros.model.'):
        return None
    return ('model/ may import only the stdlib, numpy, scipy, yaml, transitions and '
            'umlm_ros.model')


def sim_violation(name):
    """Why ``name`` may not be imported by the simulation layer, or None if it may."""
    top = name.split('.')[0]
    if top == 'rclpy' or top.endswith(ROS_INTERFACE_SUFFIXES):
        return 'sim/ must not import ROS (rclpy or interface packages)'
    if name == 'umlm_ros.nodes' or name.startswith('umlm_ros.nodes.'):
        return 'sim/ must not import the ROS node layer'
    return None


def layer_modules(layer):
    """(dotted module name, path) of every Python file under ``umlm_ros/<layer>/``."""
    layer_dir = PACKAGE_DIR / layer
    modules = []
    for path in sorted(layer_dir.rglob('*.py')):
        relative = path.relative_to(PACKAGE_DIR.parent).with_suffix('')
        modules.append(('.'.join(relative.parts), path))
    return modules


def violations(layer, rule):
    found = []
    for module_name, path in layer_modules(layer):
        for name in imported_modules(path.read_text(encoding='utf-8'), module_name):
            reason = rule(name)
            if reason:
                found.append(f'{path.relative_to(PACKAGE_DIR.parent)}: imports {name}: {reason}')
    return found


def test_model_layer_imports_only_its_allowed_libraries():
    modules = layer_modules('model')
    assert modules, f'no model modules found under {PACKAGE_DIR / "model"}: scan is broken'
    found = violations('model', model_violation)
    assert not found, '\n'.join(found)


def test_sim_layer_imports_no_ros():
    if not (PACKAGE_DIR / 'sim').is_dir():
        pytest.skip('umlm_ros/sim/ does not exist yet')
    assert layer_modules('sim'), 'umlm_ros/sim/ exists but holds no modules'
    found = violations('sim', sim_violation)
    assert not found, '\n'.join(found)


@pytest.mark.parametrize(
    ('source', 'forbidden'),
    [
        ('import rclpy', 'rclpy'),
        ('from sensor_msgs.msg import JointState', 'sensor_msgs.msg'),
        ('import mujoco', 'mujoco'),
        ('import matplotlib.pyplot as plt', 'matplotlib.pyplot'),
        ('from ..sim import mjcf', 'umlm_ros.sim'),
        ('def f():\n    import rclpy.node', 'rclpy.node'),
        ('import importlib\nimportlib.import_module("mujoco")', 'mujoco'),
    ],
)
def test_model_rule_rejects_non_model_imports(source, forbidden):
    names = imported_modules(source, 'umlm_ros.model.kinematics')
    assert forbidden in names
    assert model_violation(forbidden)


@pytest.mark.parametrize(
    'source',
    [
        'import numpy as np',
        'from scipy.optimize import brentq',
        'import yaml',
        'from dataclasses import dataclass',
        'from . import errors',
        'from .errors import PlanningError',
        'from umlm_ros.model.kinematics import solve',
    ],
)
def test_model_rule_accepts_model_imports(source):
    names = imported_modules(source, 'umlm_ros.model.planner')
    assert names
    assert all(model_violation(name) is None for name in names), names


def test_relative_import_in_package_init_resolves_to_the_package():
    assert imported_modules('from .errors import E', 'umlm_ros.model.__init__') == [
        'umlm_ros.model.errors'
    ]


@pytest.mark.parametrize(
    ('name', 'ok'),
    [
        ('rclpy', False),
        ('std_srvs.srv', False),
        ('geometry_msgs.msg', False),
        ('umlm_ros.nodes.planner_node', False),
        ('mujoco', True),
        ('numpy', True),
        ('umlm_ros.model.kinematics', True),
    ],
)
def test_sim_rule(name, ok):
    assert (sim_violation(name) is None) == ok
