"""Every ``ros2 topic echo`` recipe in the README and docs/ that sets a ``--qos-*`` option also sets
``--qos-reliability reliable``: in ros2cli 0.32 (Jazzy) ``echo`` builds its QoS from the best-effort
``sensor_data`` profile as soon as any ``--qos-*`` option is given (ros2topic/verb/echo.py ``choose_qos``), and
``--qos-depth 10000`` alone lost 89 and 166 of 10001 states.  And the docs say what ``ros2 topic hz`` shows."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _echo_commands() -> list[tuple[str, str]]:
    out = []
    for path in DOCS:
        for m in re.finditer(r"ros2 topic echo [^\n`#]*", path.read_text()):
            out.append((path.name, m.group(0).strip()))
    return out


def test_the_recipes_exist():
    found = {name for name, _ in _echo_commands() if "--qos-" in _}
    assert {"README.md", "bags.md"} <= found, found


def test_every_echo_with_a_qos_option_is_reliable():
    for name, cmd in _echo_commands():
        if "--qos-" in cmd:
            assert "--qos-reliability reliable" in cmd, (name, cmd)


def test_topic_hz_under_load_is_explained():
    for path in (ROOT / "README.md", ROOT / "docs" / "bags.md"):
        text = path.read_text()
        assert "ros2 topic hz" in text and "best effort" in text and "sensor_data" in text, path.name
