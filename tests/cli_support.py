"""Running an entry point's ``main()`` in the test process, shared by the CLI tests of every folder
(pytest puts ``tests/``, where the root conftest lives, on ``sys.path``)."""
import sys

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
