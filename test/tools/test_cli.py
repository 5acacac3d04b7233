"""The options every tool shares (umlm_ros/tools/cli.py), and that every tool takes them."""

import argparse
import importlib

import pytest

from umlm_ros.model import ModelError, load_parameters
from umlm_ros.model.parameters import default_config_path
from umlm_ros.tools.cli import add_params_arguments, parameters_from_arguments

TOOLS = ('kinematics_report', 'optimize_gripper', 'gripper_force_figures', 'write_scene',
         'render_cycle', 'loading_cycle')


def parser(**kwargs):
    result = argparse.ArgumentParser(prog='tool')
    add_params_arguments(result, **kwargs)
    return result


def test_params_files_repeat_and_default_to_the_packaged_file_and_its_group(tmp_path):
    assert parameters_from_arguments(parser().parse_args([])) == load_parameters()
    override = tmp_path / 'group_a.yaml'
    override.write_text('/**:\n  ros__parameters:\n    gripper_group: A\n')
    args = parser().parse_args(['--params-file', str(default_config_path()),
                                '--params-file', str(override)])
    assert args.params_file == [default_config_path(), override]
    assert args.gripper_group is None
    assert parameters_from_arguments(args).gripper_group == 'A'  # the later file's
    args = parser().parse_args(['--params-file', str(default_config_path()),
                                '--params-file', str(override), '--gripper-group', 'B'])
    assert parameters_from_arguments(args).gripper_group == 'B'  # the option over the files


def test_an_unknown_group_is_a_model_error():
    with pytest.raises(ModelError, match='gripper_group'):
        parameters_from_arguments(parser().parse_args(['--gripper-group', 'Z']))


def test_a_tool_that_selects_no_group_has_no_group_option():
    args = parser(gripper_group=False).parse_args([])
    assert not hasattr(args, 'gripper_group')
    assert parameters_from_arguments(args) == load_parameters()


@pytest.mark.parametrize('name', TOOLS)
def test_every_tool_takes_the_shared_options(name):
    module = importlib.import_module(f'umlm_ros.tools.{name}')
    actions = {action.dest: action for action in module._parser()._actions}
    params_file = actions['params_file']
    assert isinstance(params_file, argparse._AppendAction) and params_file.default is None
    if name == 'optimize_gripper':
        assert 'gripper_group' not in actions
    else:
        assert actions['gripper_group'].default is None


def test_loading_cycle_refuses_an_unknown_group_before_it_starts_a_node(capsys):
    from umlm_ros.tools.loading_cycle import main

    assert main(['--gripper-group', 'Z', '--no-record']) == 2
    assert 'gripper_group' in capsys.readouterr().err
