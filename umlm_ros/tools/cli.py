"""Command-line options every tool shares: the parameters files and the gripper group.

One definition, so that the tools agree (docs/interfaces.md): ``--params-file`` may be repeated
(a later file overrides an earlier one parameter by parameter, as repeated ``--params-file``
arguments do in ROS 2) and defaults to the packaged ``config/umlm.yaml``; ``--gripper-group``
defaults to the files' ``gripper_group``::

    parser = argparse.ArgumentParser(prog="my_tool")
    add_params_arguments(parser)
    args = parser.parse_args()
    params = parameters_from_arguments(args)  # may raise ModelError
"""

from __future__ import annotations

import argparse
from pathlib import Path

from umlm_ros.model import UMLMParameters, load_parameters

PARAMS_FILE_HELP = (
    "ROS 2 params file (/**: ros__parameters:); repeat it to layer files, a later one "
    "overriding an earlier one (default: the packaged config/umlm.yaml)"
)
GRIPPER_GROUP_HELP = (
    "gripper design group: A, B or a group a params file adds "
    "(default: the params file's gripper_group, B in the packaged file)"
)


def add_params_arguments(
    parser: argparse.ArgumentParser, *, gripper_group: bool = True
) -> None:
    """Add ``--params-file PATH`` (repeatable) and, unless told not to, ``--gripper-group NAME``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The tool's parser; the options land in ``params_file`` (a list of paths or None) and
        ``gripper_group`` (a name or None).
    gripper_group : bool
        False for a tool that does not use the selected group (the optimiser designs one).
    """
    parser.add_argument("--params-file", type=Path, action="append", default=None,
                        metavar="PATH", help=PARAMS_FILE_HELP)
    if gripper_group:
        parser.add_argument("--gripper-group", default=None, metavar="NAME",
                            help=GRIPPER_GROUP_HELP)


def parameters_from_arguments(args: argparse.Namespace) -> UMLMParameters:
    """Load the parameters the options of :func:`add_params_arguments` name.

    Raises
    ------
    umlm_ros.model.ModelError
        If a file cannot be read, a parameter is invalid or the group is unknown.
    """
    return load_parameters(args.params_file, getattr(args, "gripper_group", None))
