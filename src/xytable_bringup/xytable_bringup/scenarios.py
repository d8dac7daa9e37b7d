"""The paper's experiments as named scenarios (controller parameter overrides). Pure."""
from __future__ import annotations

# name -> (description, controller overrides)
SCENARIOS: dict[str, tuple[str, dict]] = {
    'pd': ('PD feedback: theta^ = 0, no adaptation (Figs. 7 top, 8)',
           {'mode': 'pd'}),
    'coulomb': ('inertia + symmetric Coulomb compensation, nominal, fixed (Fig. 3 top)',
                {'mode': 'fixed', 'friction_model': 'coulomb', 'direction_dependent': False,
                 'initial_fraction': 1.0}),
    'coulomb-adaptive': ('inertia + symmetric Coulomb, from nominal, adaptive (Fig. 3 bottom)',
                         {'mode': 'adaptive', 'friction_model': 'coulomb',
                          'direction_dependent': False, 'initial_fraction': 1.0}),
    'viscous': ('Coulomb + viscous, direction dependent, nominal, fixed (Fig. 4 top)',
                {'mode': 'fixed', 'friction_model': 'viscous', 'direction_dependent': True,
                 'initial_fraction': 1.0}),
    'viscous-adaptive': ('Coulomb + viscous, from nominal, adaptive (Fig. 4 bottom)',
                         {'mode': 'adaptive', 'friction_model': 'viscous',
                          'direction_dependent': True, 'initial_fraction': 1.0}),
    'full': ('full extended model, nominal, fixed (Fig. 5 top)',
             {'mode': 'fixed', 'friction_model': 'full', 'direction_dependent': True,
              'initial_fraction': 1.0}),
    'full-adaptive': ('full extended model, from nominal, adaptive (Fig. 5 bottom)',
                      {'mode': 'adaptive', 'friction_model': 'full', 'direction_dependent': True,
                       'initial_fraction': 1.0}),
    'full-80': ('full model, 80 % of nominal, fixed (Fig. 6 top)',
                {'mode': 'fixed', 'friction_model': 'full', 'direction_dependent': True,
                 'initial_fraction': 0.8}),
    'full-80-adaptive': ('full model, from 80 % of nominal, adaptive (Fig. 6 bottom)',
                         {'mode': 'adaptive', 'friction_model': 'full',
                          'direction_dependent': True, 'initial_fraction': 0.8}),
    'full-unknown-adaptive': ('full model, parameters unknown (0 %), adaptive (Fig. 7 bottom, '
                              'Figs. 11-12): the headline experiment',
                              {'mode': 'adaptive', 'friction_model': 'full',
                               'direction_dependent': True, 'initial_fraction': 0.0}),
}
DEFAULT_SCENARIO = 'full-unknown-adaptive'


def scenario_overrides(name: str) -> dict:
    """Controller overrides of a scenario; ValueError listing the known names otherwise."""
    if name not in SCENARIOS:
        raise ValueError(f'unknown scenario {name!r}; known: {", ".join(SCENARIOS)} '
                         '(./xytable run --list)')
    return dict(SCENARIOS[name][1])
