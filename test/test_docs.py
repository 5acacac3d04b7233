"""docs/interfaces.md stays true to the code: executables, tool options, parameters."""

import importlib
import re
from pathlib import Path

from umlm_ros.model.parameters import flatten, load_parameters

ROOT = Path(__file__).resolve().parents[1]
INTERFACES = (ROOT / "docs" / "interfaces.md").read_text()


def _console_scripts():
    text = (ROOT / "setup.py").read_text()
    block = re.search(r"CONSOLE_SCRIPTS = \[(.*?)\]", text, re.S).group(1)
    return re.findall(r"'(\w+) = ", block)


def _entry_modules():
    text = (ROOT / "setup.py").read_text()
    block = re.search(r"CONSOLE_SCRIPTS = \[(.*?)\]", text, re.S).group(1)
    return dict(re.findall(r"'(\w+) = ([\w.]+):main'", block))


def test_every_executable_is_documented():
    scripts = _console_scripts()
    assert scripts
    for name in scripts:
        assert f"| `{name}` |" in INTERFACES, name


def test_every_tool_option_is_documented_in_its_section():
    tools = {name: importlib.import_module(module) for name, module in _entry_modules().items()}
    assert "kinematics_report" in tools
    for name, module in tools.items():
        if not hasattr(module, "_parser"):
            continue  # a ROS node: its parameters are checked elsewhere
        section = INTERFACES.split(f"### `{name}`", 1)
        assert len(section) == 2, f"docs/interfaces.md has no section for {name}"
        body = section[1].split("\n### ", 1)[0]
        for action in module._parser()._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help":
                    assert f"`{option}" in body, f"{name} {option}"


def test_every_parameter_is_documented():
    for name in flatten(load_parameters()):
        section, _, rest = name.partition(".")
        leaf = rest.rsplit(".", 1)[-1] if rest else section
        assert f"`{section}" in INTERFACES, section
        assert re.search(rf"(?<![\w.]){re.escape(leaf)}(?![\w])", INTERFACES), name
