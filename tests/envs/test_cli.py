"""The envs command lines (``python -m upn_trl.envs.show`` / ``.experts``): Hydra configs, results
on stdout, and a bad value as one ``error:`` line with exit status 2, like every other entry point."""
import json
import subprocess
import sys

import cv2
import pytest

from cli_support import call_main
from upn_trl.envs import experts, show


def test_show_writes_png(tmp_path, monkeypatch, capsys):
    out = tmp_path / "s.png"
    code, printed, _ = call_main(show.main, "task=point_vovg", "num=3", "image_size=48", "scale=1", f"out={out}",
                             monkeypatch=monkeypatch, capsys=capsys)
    image = cv2.imread(str(out))
    assert code == 0 and printed.strip() == str(out)
    assert image is not None and image.shape[0] == 48 and image.shape[1] > 4 * 48


def test_show_draws_the_ant_at_its_start_beside_the_point_robot_at_the_goal(tmp_path, monkeypatch, capsys):
    import numpy as np

    from upn_trl.envs import scene

    out = tmp_path / "ant.png"
    code, _, _ = call_main(show.main, "task=ant_fovg", "num=2", "image_size=64", "scale=1", f"out={out}",
                           monkeypatch=monkeypatch, capsys=capsys)
    image = cv2.imread(str(out))[..., ::-1]
    observation, goal = image[:, :64], image[:, 66:130]
    legs = lambda rgb: (np.abs(rgb.astype(int) - scene.ANT_LEG_COLOR).sum(-1) < 60).sum()  # noqa: E731
    # anti-aliased edges elsewhere may come near the legs' colour in a pixel or two
    assert code == 0 and legs(observation) > 10 and legs(goal) <= 2


def test_experts_cli_prints_json(monkeypatch, capsys):
    code, printed, _ = call_main(experts.main, "task=point_fovg", "num=4", monkeypatch=monkeypatch, capsys=capsys)
    report = json.loads(printed)
    assert code == 0 and report["num"] == 4 and report["split"] == "test"
    again = experts.success_rates("point_fovg", num=4)
    assert {k: v for k, v in report.items() if k != "expert_seconds"} == {k: v for k, v in again.items() if k != "expert_seconds"}
    assert 0 <= report["greedy_success"] <= 1


@pytest.mark.parametrize("main, argv, message", [
    (experts.main, (), "task: missing mandatory value"),
    (experts.main, ("task=ant",), "task='ant': unknown task"),
    (experts.main, ("task=point_fovg", "num=0"), "num=0: must be >= 1"),
    (experts.main, ("task=point_fovg", "split=dev"), "split='dev': must be one of"),
    (experts.main, ("point_fovg",), "point_fovg"),  # the old positional task is refused, not ignored
    (show.main, ("task=point_fovg", "backend=vulkan"), "backend='vulkan': must be one of 'opencv', 'mujoco'"),
    (show.main, ("task=point_fovg", "scale=0"), "scale=0: must be >= 1"),
    (show.main, ("task=point_fovg", "sizes=3"), "sizes"),
])
def test_bad_values_are_one_line_with_status_2(main, argv, message, monkeypatch, capsys):
    code, _, err = call_main(main, *argv, monkeypatch=monkeypatch, capsys=capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], err


def test_real_process_from_a_fresh_directory(tmp_path):
    """Through ``python -m``: the PNG is the only file left in the working directory."""
    result = subprocess.run([sys.executable, "-m", "upn_trl.envs.show", "task=point_fovg", "num=2", "image_size=48"],
                            cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip() == "show_point_fovg.png"
    assert [p.name for p in tmp_path.iterdir()] == ["show_point_fovg.png"]
