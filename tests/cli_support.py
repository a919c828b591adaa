"""Running an entry point's ``main()`` in the test process, and finding a CLI's child processes,
shared by the CLI tests of every folder (pytest puts ``tests/``, where the root conftest lives, on
``sys.path``)."""
import sys
from pathlib import Path

import pytest

import upn_trl.cli as cli


def call_main(main, *argv, monkeypatch, capsys):
    """Runs an entry point in this process exactly as ``python -m upn_trl.<verb> argv`` would
    (the modules' ``__main__`` block only calls ``main()``); returns (exit status, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["upn_trl", *argv])
    monkeypatch.setenv("HYDRA_FULL_ERROR", "0")  # main() sets it; restored afterwards
    monkeypatch.setattr(cli, "_SHOW_TRACEBACKS", False)
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        main()
        raise SystemExit(0)
    out, err = capsys.readouterr()
    return info.value.code, out, err


def _state_and_parent(pid: int | str) -> tuple[str, int] | None:
    """A process's state letter and parent PID from /proc/<pid>/stat, or None once it has gone."""
    try:
        fields = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return fields[0], int(fields[1])


def child_pids(pid: int, command_contains: str = "") -> list[int]:
    """Live direct children of ``pid`` whose command line contains ``command_contains`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (stat := _state_and_parent(entry.name)) and stat[1] == pid and stat[0] != "Z":
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:  # it exited while we looked
                continue
            if command_contains in command:
                found.append(int(entry.name))
    return found


def is_alive(pid: int) -> bool:
    """Whether ``pid`` is a running (not exited, not zombie) process."""
    stat = _state_and_parent(pid)
    return stat is not None and stat[0] != "Z"
