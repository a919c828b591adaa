"""The trainer's ThreadGovernor: one thread fewer per core another process keeps busy, decided on
two agreeing readings, and the full count back when the machine is idle again."""
from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from upn_trl.training.threads import ThreadGovernor, busy_ticks, machine_sample


class _Machine:
    """Readings of a machine whose other processes use ``others`` cores while we use ``ours``."""

    def __init__(self):
        self.now, self.busy, self.own = 0.0, 0.0, 0.0
        self.reads = 0

    def advance(self, seconds, *, others, ours=2.0):
        self.now += seconds
        self.busy += (others + ours) * seconds
        self.own += ours * seconds

    def sample(self):
        self.reads += 1
        return self.now, self.busy, self.own


def _governor(machine, *, threads=2, cores=2):
    applied = []
    governor = ThreadGovernor(threads, cores=cores, check_every_s=5.0, sample=machine.sample,
                              set_threads=applied.append)
    return governor, applied


def _run(governor, machine, seconds, *, others):
    changes = []
    for _ in range(int(seconds // 5)):
        machine.advance(5.0, others=others)
        changed = governor.check(machine.now)
        if changed is not None:
            changes.append(changed)
    return changes


def test_an_idle_machine_keeps_the_configured_count():
    machine = _Machine()
    governor, applied = _governor(machine)
    governor.check(machine.now)
    assert _run(governor, machine, 60, others=0.05) == [] and applied == []


def test_a_busy_neighbour_takes_a_thread_and_gives_it_back_when_it_stops():
    machine = _Machine()
    governor, applied = _governor(machine)
    governor.check(machine.now)
    assert _run(governor, machine, 30, others=1.0) == [1]
    assert governor.threads == 1 and abs(governor.others - 1.0) < 1e-9
    assert _run(governor, machine, 30, others=0.0) == [2]
    assert applied == [1, 2]


def test_a_single_burst_changes_nothing():
    machine = _Machine()
    governor, applied = _governor(machine)
    governor.check(machine.now)
    _run(governor, machine, 5, others=1.0)  # one reading of a busy machine
    assert _run(governor, machine, 30, others=0.0) == [] and applied == []


def test_a_share_below_the_threshold_is_not_a_taken_core():
    governor = ThreadGovernor(2, cores=2, sample=lambda: None, set_threads=lambda n: None)
    assert governor.target(0.25) == 2 and governor.target(0.35) == 1 and governor.target(1.9) == 1


def test_the_count_stays_within_one_and_the_configured_count():
    governor = ThreadGovernor(2, cores=4, sample=lambda: None, set_threads=lambda n: None)
    assert governor.target(1.0) == 2  # three cores left: still the configured 2
    assert governor.target(3.0) == 1 and governor.target(10.0) == 1


def test_it_reads_the_machine_only_every_check_interval_and_ignores_unreadable_readings():
    machine = _Machine()
    governor, _ = _governor(machine)
    governor.check(0.0)
    governor.check(1.0)
    governor.check(4.9)
    assert machine.reads == 1
    silent = ThreadGovernor(2, cores=2, check_every_s=0.0, sample=lambda: None, set_threads=pytest.fail)
    assert all(silent.check(float(t)) is None for t in range(5))


def test_the_machine_reading_counts_this_process_cpu_time():
    first = machine_sample()
    if first is None:
        pytest.skip("/proc/stat is not readable here (not Linux)")
    total = 0
    for i in range(300_000):  # some CPU time of our own
        total += i * i
    second = machine_sample()
    assert second[0] > first[0] and second[1] >= first[1] and second[2] > first[2]


def test_a_vms_steal_time_is_not_busy_time():
    line = "cpu 100 10 50 9000 70 20 30 0 0 0".split()
    stolen = line[:8] + ["5000"] + line[9:]            # the 8th counter: steal
    assert busy_ticks(line) == 100 + 10 + 50 + 20 + 30
    assert busy_ticks(stolen) == busy_ticks(line)
    assert busy_ticks(line[:4] + ["99999"] + line[5:]) == busy_ticks(line)   # idle is not busy either


def test_the_cpu_trainer_adapts_and_the_option_is_typed():
    from hydra import compose, initialize_config_dir

    from upn_trl.config_path import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        assert compose("upn_point").trainer.adapt_threads is True
        off = compose("upn_point", overrides=["trainer.adapt_threads=false"])
    assert OmegaConf.to_object(off.trainer).adapt_threads is False
