"""``alpha = auto``: the exploration weight of a trial, set from the start policy's prediction.

The rule (LearnerConfig.alpha 'auto', with the 'normalised' or 'info-gain' term):

    alpha_k = f * C0 / X0 * 2^-s

* C0 = sum_t E[c_t] at the search's start policy: the expected cost the search can still
  remove (J's cost part lies in [0, H]; the start policy's value is the range left to it).
* X0 = the unweighted term's scale at the start policy: sum_t I_t for 'info-gain' (>= 0, in
  nats); 1 for 'normalised', whose term is measured from the start policy (0 there) in nats
  per state dimension and step, so its natural unit is one nat.
* f = LearnerConfig.auto_fraction (default 0.1): at the start policy the exploration reward
  is worth f of the expected cost, so it can tip the search towards informative policies
  without outweighing the task. The paper's unnormalised term moved by ~1400 nats where the
  cost moved by 33 (REPRODUCTION.md): a weight tied to the cost is what makes alpha carry
  over between systems and units.
* s = the number of controlled trials solved so far (the real-cost success rule): once the task
  is solved the weight halves with every further success, so a solved run exploits.

Where X0 is 0 (a model certain everywhere the start policy goes) or C0 is 0, alpha is 0.
"""

from __future__ import annotations

import math


def auto_alpha(parts: dict, exploration: str, fraction: float, n_solved: int) -> float:
    """alpha_k from ``parts`` = Objective.breakdown at the start policy (its 'cost' and
    'info' entries), the term ``exploration``, f = ``fraction`` and s = ``n_solved``."""
    if exploration == "info-gain":
        scale = float(parts["info"].sum())
    elif exploration == "normalised":
        scale = 1.0
    else:
        raise ValueError(f"alpha 'auto' needs exploration 'normalised' or 'info-gain', "
                         f"got {exploration!r}")
    cost = float(parts["cost"])
    if not (math.isfinite(cost) and math.isfinite(scale)):
        raise ValueError(f"alpha 'auto': the start policy's prediction is not finite "
                         f"(cost {cost}, scale {scale})")
    if scale <= 0 or cost <= 0:
        return 0.0
    return fraction * cost / scale * 0.5 ** n_solved
