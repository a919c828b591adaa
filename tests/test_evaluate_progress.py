"""``upn_trl.evaluate.rollout_policy``'s progress bar: on stderr, one tick per batched env step."""
from tqdm.auto import tqdm

import upn_trl.evaluate as evaluate_module
from upn_trl.envs import make_env
from upn_trl.evaluate import rollout_policy


def _env():
    return make_env("point_fovg", seed=0, image_size=48, batch_size=(2,), max_episode_steps=3)


def test_progress_bar_counts_the_steps_on_stderr(capsys, monkeypatch):
    counts = []

    class CountingBar(tqdm):
        def close(self):
            counts.append(self.n)
            super().close()

    monkeypatch.setattr(evaluate_module, "tqdm", CountingBar)
    rollout = rollout_policy(_env(), None, 3, progress="evaluate random")
    out, err = capsys.readouterr()
    assert rollout.shape == (2, 3) and counts[0] == 3
    assert out == "" and "evaluate random" in err


def test_no_progress_bar_unless_asked(capsys):
    rollout_policy(_env(), None, 3)
    assert capsys.readouterr() == ("", "")
