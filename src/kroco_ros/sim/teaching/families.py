"""Teaching-style families (issue 19 item 2): how a teacher goes about a skill, beyond
pace, force and dwell, drawn per demonstration from `families` in sim/scenes.yaml.

A dimension (`ending`, `surface`, `path`, `turning`, `search`) applies to some skills and
has values with their probabilities, the first one the default (the teacher as before
families existed). A dimension `implied_by: environment` is not a manner of the hand but
a kind of scene: its drawn value picks the environment, among the skill's environments
tagged `family: {dimension: value}` in sim/scenes.yaml (untagged ones are the default
value's). The others are drawn on their own and the teacher's plan follows them.

Every draw here comes from the demonstration's own family stream (a child of its seed,
`Generator.spawn`), one uniform number per applicable dimension whatever the
probabilities, so the other draws of a demonstration are the same as before families
existed and a demonstration of only default values is the one it was.

The plan says its values in `plan.info['family_<dimension>']`; a dataset entry stores
them as attributes of those names, plus `family`: its non-default values joined by '+'
in the dimensions' order, or 'plain' (values are unique across dimensions).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from kroco_ros.core.recognition.dataset import PLAIN_FAMILY

from .scenes import load_scenes

PLAIN = PLAIN_FAMILY  # the `family` of a demonstration with only default values
PREFIX = 'family_'  # plan.info keys and dataset attributes: family_<dimension>


def spec() -> dict:
    """The `families` section of sim/scenes.yaml: dimension -> its description."""
    return load_scenes().get('families', {})


def default(dimension: str) -> str:
    """The default value of a dimension: the first listed."""
    return next(iter(spec()[dimension]['values']))


def dimensions(skill: str) -> list[str]:
    """The dimensions that apply to `skill`, in the order of sim/scenes.yaml."""
    return [d for d, s in spec().items() if skill in s.get('skills', ())]


def plain(skill: str) -> dict[str, str]:
    """Every dimension of `skill` at its default: the teacher as before families existed
    (for `Demonstration(families_given=...)`)."""
    return {d: default(d) for d in dimensions(skill)}


def implied(dimension: str) -> bool:
    """Whether a dimension's value is the environment's (tagged on it), not drawn apart."""
    return spec()[dimension].get('implied_by') == 'environment'


def tags(environment: str) -> dict[str, str]:
    """The family values an environment implies (its `family` entry)."""
    env = load_scenes()['environments'][environment]
    return {str(k): str(v) for k, v in (env.get('family') or {}).items()}


def _env_value(environment: str, dimension: str) -> str:
    return tags(environment).get(dimension, default(dimension))


def _available(skill: str, dimension: str) -> list[str]:
    """The values of a dimension this skill can be shown with: for an implied one, those
    with an environment in the skill's list (the default always)."""
    values = list(spec()[dimension]['values'])
    if not implied(dimension):
        return values
    envs = load_scenes()['skills'][skill]['environments']
    have = {_env_value(e, dimension) for e in envs}
    return [v for v in values if v == values[0] or v in have]


def _draw_value(fam: np.random.Generator, skill: str, dimension: str) -> str:
    probs = spec()[dimension]['values']
    values = _available(skill, dimension)
    p = np.array([float(probs[v]) for v in values])
    u = fam.random()  # one number per dimension, whatever the probabilities
    if p.sum() <= 0.0:
        return values[0]
    c = np.cumsum(p / p.sum())
    return values[min(int(np.searchsorted(c, u, side='right')), len(values) - 1)]


def choose(
    skill: str,
    rng: np.random.Generator,
    fam: np.random.Generator,
    environment: str | None = None,
    given: Mapping[str, str] | None = None,
) -> tuple[str, dict[str, str]]:
    """The environment and the family values of one demonstration of `skill`.

    `rng` is the demonstration's main stream: it draws the environment among the untagged
    ones exactly as before families existed (unless `environment` is given), so a plain
    demonstration is unchanged; `fam` draws the values and, for a non-default implied
    value, the environment tagged with it. `given` overrides drawn values (tests); a given
    `environment` sets the implied ones."""
    cfg = load_scenes()
    envs = list(cfg['skills'][skill]['environments'])
    dims = dimensions(skill)
    values = {d: _draw_value(fam, skill, d) for d in dims}
    for d, v in (given or {}).items():
        if d not in dims:
            raise ValueError(f'family dimension {d!r} does not apply to {skill}')
        if v not in spec()[d]['values']:
            raise ValueError(f'{v!r} is not a value of family dimension {d!r}')
        values[d] = str(v)
    inferred = [d for d in dims if implied(d)]
    if environment is not None:
        values.update({d: _env_value(environment, d) for d in inferred})
        return environment, values
    plain = [e for e in envs if not any(_env_value(e, d) != default(d) for d in inferred)]
    drawn = str(rng.choice(plain))  # the draw as before families
    if all(values[d] == default(d) for d in inferred):
        return drawn, values
    fits = [e for e in envs if all(_env_value(e, d) == values[d] for d in inferred)]
    if not fits:
        raise ValueError(f'{skill}: no environment with families {values}')
    return str(fam.choice(fits)), values


def summary(values: Mapping[str, str]) -> str:
    """The `family` of a demonstration with these values (dimension -> value): its
    non-default values in the dimensions' order joined by '+', or 'plain'."""
    out = [str(values[d]) for d in spec() if d in values and values[d] != default(d)]
    return '+'.join(out) or PLAIN


def attrs(info: Mapping) -> dict[str, str]:
    """The family attributes of a dataset entry from its plan's info: `family_<dim>` for
    every dimension the plan names, and the summary `family`."""
    values = {k[len(PREFIX) :]: str(v) for k, v in info.items() if k.startswith(PREFIX)}
    out = {PREFIX + d: v for d, v in values.items()}
    out['family'] = summary(values)
    return out


def check() -> list[str]:
    """What is wrong with the `families` section (empty: nothing): unknown skills or
    dimensions, negative probabilities, a value named in two dimensions, an environment
    tagged with a value its dimension does not have."""
    cfg = load_scenes()
    problems = []
    seen: dict[str, str] = {}
    for d, s in spec().items():
        for sk in s.get('skills', ()):
            if sk not in cfg['skills']:
                problems.append(f'{d}: unknown skill {sk}')
        for v, p in s['values'].items():
            if float(p) < 0.0:
                problems.append(f'{d}: negative probability of {v}')
            if v in seen:
                problems.append(f'{v} is a value of both {seen[v]} and {d}')
            seen[v] = d
    for name, env in cfg['environments'].items():
        for d, v in (env.get('family') or {}).items():
            if d not in spec() or not implied(d):
                problems.append(f'{name}: {d} is not a dimension implied by environment')
            elif v not in spec()[d]['values']:
                problems.append(f'{name}: {v} is not a value of {d}')
    return problems
