"""Teaching-style families (issue 19 item 2, sim/teaching/families.py): drawn per
demonstration, stored with each dataset entry, and physically sane, on short runs."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pybullet')

from kroco_ros.core.recognition.dataset import read_dataset, write_dataset
from kroco_ros.core.recognition.training import windows_from_dataset
from kroco_ros.sim.teaching import families
from kroco_ros.sim.teaching.generate import DemoSpec, simulate_one
from kroco_ros.sim.teaching.scenes import load_scenes


def test_the_families_section_is_consistent():
    assert families.check() == []
    spec = families.spec()
    assert list(spec) == ['ending', 'surface', 'path', 'turning', 'search']
    defaults = ['withdrawn', 'table', 'straight', 'grasp', 'none']
    assert [families.default(d) for d in spec] == defaults
    for d, s in spec.items():
        assert sum(float(p) for p in s['values'].values()) == pytest.approx(1.0), d


def test_default_values_leave_the_environment_draw_as_it_was():
    """The environment of a demonstration whose families are all default is the main
    stream's draw among the untagged environments, as before families existed; the
    families' own draws come from a child stream and take nothing from the main one."""
    cfg = load_scenes()
    for skill, choice in cfg['skills'].items():
        plain = [e for e in choice['environments'] if not families.tags(e)]
        for seed in range(5):
            rng, before = np.random.default_rng(seed), np.random.default_rng(seed)
            fam = rng.spawn(1)[0]
            given = {d: families.default(d) for d in families.dimensions(skill)}
            env, values = families.choose(skill, rng, fam, given=given)
            assert env == str(before.choice(plain)) and values == given
            assert rng.random() == before.random()  # the main stream goes on unchanged


def test_summary_names_the_non_default_values():
    assert families.summary({'surface': 'table', 'search': 'none'}) == 'plain'
    assert families.summary({'search': 'search', 'surface': 'wall'}) == 'wall+search'
    a = families.attrs({'family_surface': 'incline', 'family_search': 'none', 'force': 3.0})
    assert a == {'family_surface': 'incline', 'family_search': 'none', 'family': 'incline'}


def test_entries_store_their_families_and_read_them_back(tmp_path):
    """generate writes `family_<dim>` for every dimension of the skill and the summary
    `family`; the dataset reader and the training windows give it back."""
    it = simulate_one(DemoSpec(0, 'touch', 0, 5))
    dims = families.dimensions('touch')
    assert {k for k in it.attrs if k.startswith('family_')} == {f'family_{d}' for d in dims}
    values = {d: it.attrs[f'family_{d}'] for d in dims}
    assert it.attrs['family'] == families.summary(values)
    write_dataset(tmp_path / 'one.h5', [it])
    ds = read_dataset(tmp_path / 'one.h5')
    assert ds.interactions[0].family == it.attrs['family']
    assert windows_from_dataset(ds).families == [it.attrs['family']]
