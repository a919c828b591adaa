"""Smoke tests of the envs command lines."""
import json

import cv2

from upn_trl.envs import experts, show


def test_show_writes_png(tmp_path):
    out = show.main(["point_vovg", "--num", "3", "--image-size", "48", "--scale", "1", "--out", str(tmp_path / "s.png")])
    image = cv2.imread(out)
    assert image is not None and image.shape[0] == 48 and image.shape[1] > 4 * 48


def test_experts_cli_prints_json(capsys):
    report = experts.main(["point_fovg", "--num", "4"])
    printed = json.loads(capsys.readouterr().out)
    assert printed["expert_success"] == report["expert_success"] and 0 <= printed["greedy_success"] <= 1
