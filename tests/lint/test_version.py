"""One version everywhere: package.xml, setup.py, `kroco_ros.__version__` and the top
version of CHANGELOG.rst say the same, as a ROS package keeps it (issue 18).

Read as text and syntax trees: setup.py is parsed, never imported (importing it runs
setuptools)."""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import kroco_ros

TOP = Path(__file__).resolve().parents[2]
# A version heading of CHANGELOG.rst: `0.2.0 (unreleased)` or `0.1.0 (2026-12-12)`,
# underlined with dashes (the format of ros2/demos and catkin_generate_changelog).
HEADING = re.compile(r'^(\d+\.\d+\.\d+) \([^)]+\)\n-+$', re.MULTILINE)


def package_xml_version() -> str:
    node = ET.parse(TOP / 'package.xml').getroot().find('version')
    assert node is not None and node.text, 'package.xml has no <version>'
    return node.text.strip()


def setup_py_version() -> str:
    tree = ast.parse((TOP / 'setup.py').read_text(), 'setup.py')
    found = [
        kw.value.value
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'setup'
        for kw in node.keywords
        if kw.arg == 'version' and isinstance(kw.value, ast.Constant)
    ]
    assert len(found) == 1, f'setup.py: expected one literal setup(version=...), found {found}'
    return found[0]


def changelog_versions() -> list[str]:
    return HEADING.findall((TOP / 'CHANGELOG.rst').read_text())


def test_the_changelog_has_version_headings():
    versions = changelog_versions()
    assert versions, 'CHANGELOG.rst: no heading like "0.2.0 (unreleased)" underlined with dashes'
    assert len(set(versions)) == len(versions), f'CHANGELOG.rst: a version twice: {versions}'


def test_one_version_everywhere():
    versions = {
        'package.xml': package_xml_version(),
        'setup.py': setup_py_version(),
        'kroco_ros.__version__': kroco_ros.__version__,
        'CHANGELOG.rst (top heading)': changelog_versions()[0],
    }
    assert len(set(versions.values())) == 1, f'the versions differ: {versions}'
