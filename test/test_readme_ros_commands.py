"""The README's ROS commands, run as printed, with the real ``ros2`` command line.

Every fenced ``bash`` block that follows a ``<!-- readme-test: ros2 -->`` marker in README.md is run line by
line in a colcon-built scratch workspace (``~/ros2_ws`` in the README is that workspace), as a user would type
it into terminals:

* ``command &`` starts a long-running command (``ros2 launch`` / ``ros2 run``) in the background; the next line
  runs once the nodes it starts are in the graph (``ros2 node list``);
* ``ros2 topic hz`` / ``ros2 topic echo`` without ``--once`` stream until Ctrl-C: they get a few seconds, then
  SIGINT, as a user watching them would;
* every other command must exit 0, unless it ends in ``# exit N`` (then it must exit N);
* ``# -> TEXT`` at the end of a line: TEXT must appear in what the command printed (the README shows the output
  a user will see, and this keeps it true);
* at the end of a block the background commands get SIGINT (Ctrl-C) and must end by themselves (not by the
  SIGKILL that follows when they hang).
"""

from __future__ import annotations

import re
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import pick_domain_id  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
MARK = "<!-- readme-test: ros2 -->"
STREAMING = re.compile(r"^ros2 topic (hz|echo|bw|delay)\b(?!.*--once)")
pytestmark = [pytest.mark.ros]


@dataclass
class Line:
    command: str
    expect: list[str] = field(default_factory=list)
    exit_code: int = 0
    background: bool = False


def readme_blocks(text: str) -> list[list[Line]]:
    """The command lines of every marked bash block (continuations joined, comments parsed)."""
    blocks = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() != MARK:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        k = j + 1
        raw: list[str] = []
        while k < len(lines) and not lines[k].startswith("```"):
            raw.append(lines[k])
            k += 1
        blocks.append(parse_lines(raw))
        i = k + 1
    return blocks


def parse_lines(raw: list[str]) -> list[Line]:
    joined: list[str] = []
    buf = ""
    for r in raw:
        if r.rstrip().endswith("\\"):
            buf += r.rstrip()[:-1] + " "
            continue
        joined.append(buf + r)
        buf = ""
    out = []
    for text in joined:
        stripped = text.strip()
        if not stripped or stripped.startswith("#"):
            continue
        command, _, comment = _split_comment(stripped)
        line = Line(command.strip())
        for part in comment.split("#"):
            part = part.strip()
            if part.startswith("->"):
                line.expect.append(part[2:].strip())
            m = re.fullmatch(r"exit (\d+)", part)
            if m:
                line.exit_code = int(m.group(1))
        if line.command.endswith("&"):
            line.background = True
            line.command = line.command[:-1].strip()
        out.append(line)
    return out


def _split_comment(text: str) -> tuple[str, str, str]:
    """Split at the first '#' that starts a shell comment (outside quotes, after white space)."""
    in_single = in_double = False
    for pos, ch in enumerate(text):
        if ch == "'" and not in_double:
            in_single = not in_single
        elif ch == '"' and not in_single:
            in_double = not in_double
        elif ch == "#" and not in_single and not in_double and (pos == 0 or text[pos - 1].isspace()):
            return text[:pos], "#", text[pos + 1 :]
    return text, "", ""


def _nodes(ws, domain: int) -> set[str]:
    r = ws.run(["ros2", "node", "list"], domain, timeout=60)
    return {n.strip() for n in r.stdout.splitlines() if n.strip().startswith("/")}


def _wait_for_new_nodes(ws, domain: int, before: set[str], proc, timeout: float = 90.0) -> set[str]:
    """Wait until the graph holds nodes that were not there before and is the same twice in a row."""
    deadline = time.monotonic() + timeout
    last: set[str] | None = None
    same = 0
    while time.monotonic() < deadline:
        assert proc.alive(), f"background command ended early:\n{proc.log()[-3000:]}"
        now = _nodes(ws, domain)
        same = same + 1 if now == last else 0
        if now - before and same >= 4:  # unchanged for 4 s: every node the command starts is up
            return now
        last = now
        time.sleep(1.0)
    raise AssertionError(f"no new nodes in {timeout:.0f} s:\n{proc.log()[-3000:]}")


def run_block(ws, domain: int, block: list[Line], home: Path, report: list[str]) -> None:
    background = []
    cwd = home
    try:
        for line in block:
            cmd = line.command.replace("~/", f"{home}/")
            next_cwd = cwd
            cd = re.match(r"cd (\S+)", cmd)
            if cd:  # the terminal stays in that directory for the next lines
                target = Path(cd.group(1))
                next_cwd = target if target.is_absolute() else cwd / target
            if line.background:
                before = _nodes(ws, domain)
                proc = ws.start(["bash", "-c", cmd], domain, cwd=cwd)
                background.append((line, proc))
                after = _wait_for_new_nodes(ws, domain, before, proc)
                report.append(f"& {line.command}: nodes {sorted(after - before)}")
                continue
            if STREAMING.match(cmd):
                proc = ws.start(["bash", "-c", cmd], domain, cwd=cwd)
                pattern = "|".join(re.escape(e) for e in line.expect) or r"\S"
                seen = proc.wait_for(pattern, timeout=40.0)
                proc.signal(signal.SIGINT)
                proc.stop(timeout=10.0)
                out, code = proc.log(), 0
                assert seen, f"{line.command}: nothing matching {pattern!r} in 40 s:\n{out[-2000:]}"
            else:
                r = ws.run(["bash", "-c", cmd], domain, timeout=180, cwd=cwd)
                # a query may be answered before discovery has reached the CLI: ask again, as a user would
                for _ in range(10):
                    if r.returncode == line.exit_code and all(e in r.stdout + r.stderr for e in line.expect):
                        break
                    time.sleep(2.0)
                    r = ws.run(["bash", "-c", cmd], domain, timeout=180, cwd=cwd)
                out, code = r.stdout + r.stderr, r.returncode
                assert code == line.exit_code, f"{line.command}: exit {code}, expected {line.exit_code}:\n{out[-3000:]}"
            for text in line.expect:
                assert text in out, f"{line.command}: {text!r} not in its output:\n{out[-3000:]}"
            report.append(f"$ {line.command}: exit {code}" + (f", shows {line.expect}" if line.expect else ""))
            cwd = next_cwd
    finally:
        for _line, proc in background:
            proc.signal(signal.SIGINT)  # Ctrl-C in that terminal
        for line, proc in background:
            code = proc.stop(timeout=20.0)
            report.append(f"Ctrl-C {line.command}: exit {code}")
            assert code is not None and code != -signal.SIGKILL, (
                f"{line.command} did not end on Ctrl-C:\n{proc.log()[-3000:]}"
            )


def test_readme_has_marked_ros_blocks():
    blocks = readme_blocks((REPO / "README.md").read_text())
    assert blocks, f"no {MARK} block in README.md"
    assert any(any(line.command.startswith("ros2 launch") for line in b) for b in blocks)
    assert any(any(line.command.startswith("ros2 run") for line in b) for b in blocks)


def test_parse_lines_reads_the_conventions():
    lines = parse_lines(
        [
            "ros2 run a b --ros-args \\",
            "  -p x:=1 &",
            "ros2 param get /n x   # -> Integer value is: 1",
            "ros2 param set /n y -4  # exit 1",
            "# a comment",
            "echo 'a # b'",
        ]
    )
    assert [ln.command for ln in lines] == [
        "ros2 run a b --ros-args    -p x:=1",
        "ros2 param get /n x",
        "ros2 param set /n y -4",
        "echo 'a # b'",
    ]
    assert lines[0].background and lines[1].expect == ["Integer value is: 1"] and lines[2].exit_code == 1


def test_readme_ros_commands_run_as_printed(ros2_ws, tmp_path):
    domain = (pick_domain_id() + 37) % 100 + 1
    home = tmp_path / "home"
    (home / "ros2_ws" / "src").mkdir(parents=True)
    (home / "ros2_ws" / "src" / "bearing_sim_ros").symlink_to(REPO)
    report: list[str] = []
    for block in readme_blocks((REPO / "README.md").read_text()):
        run_block(ros2_ws, domain, block, home, report)
    print("\n".join(report))
