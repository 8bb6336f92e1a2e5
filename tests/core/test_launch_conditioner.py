"""`kroco launch --conditioned-wrench` gives kroco-conditioner the segmenter's conditioning
parameters from the same files, and checks them before anything starts; `--policy`
starts it with the policy's model. Nothing is started here."""

import argparse
from types import SimpleNamespace

import pytest

from kroco_ros.cli import launch, main
from kroco_ros.cli.launch import _policy_graph, _segmenter_conditioning, add_arguments

PARAMS = """
kroco_segmenter:
  ros__parameters:
    force_threshold: 3.0
    filter_cutoff_hz: 20.0
    filter_rate_hz: 250.0
    payload_file: /tmp/some payload.yaml
kroco_conditioner:
  ros__parameters:
    filter_cutoff_hz: 7.0
"""
PROFILE = """
/**:
  ros__parameters:
    driver_subtracts_payload: true
kroco_segmenter:
  ros__parameters:
    filter_rate_hz: 500.0
"""


def test_the_conditioner_gets_the_segmenters_conditioning_parameters(tmp_path):
    params, profile = tmp_path / 'kroco.yaml', tmp_path / 'profile.yaml'
    params.write_text(PARAMS)
    profile.write_text(PROFILE)
    rules = _segmenter_conditioning([str(params), str(profile)], '')
    given = dict(r.split(':=', 1) for r in rules[1::2])
    assert rules[::2] == ['-p'] * len(given)
    # The segmenter's (the profile's last, as it wins), not the segmenter's other ones,
    # and the segmenter's cutoff over the conditioner's own section: the same signal.
    assert given == {
        'filter_cutoff_hz': '20.0',
        'filter_rate_hz': '500.0',
        'payload_file': '"/tmp/some payload.yaml"',
        'driver_subtracts_payload': 'true',
    }
    assert _segmenter_conditioning([str(params)], 'left') == []  # another namespace's


def test_launch_refuses_conditioning_the_conditioner_would_refuse_before_starting(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(PARAMS.replace('filter_cutoff_hz: 20.0', 'filter_cutoff_hz: 200.0'))
    assert main(['launch', '--conditioned-wrench', '--params-file', str(bad)]) == 2
    err = capsys.readouterr().err
    assert 'kroco_conditioner: parameter filter_cutoff_hz = 200.0' in err, err
    # Without the flag no conditioner is started, so none is named.
    assert main(['launch', '--params-file', str(bad)]) == 2
    assert 'kroco_conditioner' not in capsys.readouterr().err


def test_the_policy_graph_starts_the_conditioner_with_the_policys_model(tmp_path, monkeypatch):
    from kroco_ros.cli import CliError
    from kroco_ros.core.policy.force_policy import ForcePolicy

    p = argparse.ArgumentParser()
    add_arguments(p)
    with pytest.raises(CliError, match='no such file'):  # the model is checked first
        _policy_graph(p.parse_args(['--policy', str(tmp_path / 'none.npz')]))
    meta: dict = {}
    monkeypatch.setattr(ForcePolicy, 'load', staticmethod(lambda path: SimpleNamespace(meta=meta)))
    # The simulated sensor's tare (a scene built once: its own test in tests/sim).
    monkeypatch.setattr(launch, '_sim_tare', lambda args, task, start: [0.5] * 6)
    extra = _policy_graph(p.parse_args(['--policy', str(tmp_path / 'p.npz')]))
    tare = ['-p', 'tare:=[0.5, 0.5, 0.5, 0.5, 0.5, 0.5]']
    assert extra['conditioner'] == ['-p', f'policy_model_path:={tmp_path / "p.npz"}', *tare]
    assert extra['policy'] == ['-p', f'model_path:={tmp_path / "p.npz"}', *tare]
    assert not any('task:=' in a for a in extra['driver']), 'an older policy: the file decides'
    with pytest.raises(CliError, match='--hole-wall: the policy was not taught in the walls'):
        _policy_graph(p.parse_args(['--policy', 'p.npz', '--hole-wall', '2']))
    # A policy taught in the walls task runs there, the hole in the wall asked for.
    meta['task'] = 'walls'
    driver = _policy_graph(p.parse_args(['--policy', 'p.npz', '--hole-wall', '2']))['driver']
    assert 'task:=walls' in driver and 'hole_wall:=2' in driver
