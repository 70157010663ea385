"""One module per movement type: ``plan(executor, movement, result, chosen)`` plans every step
the movement will run (verified) before anything moves, ``execute(executor, planned,
result)`` runs them and judges the movement.

- :mod:`~aros_sim.movements.request`: the request gesture (a hand-over's, grasp-ready);
- :mod:`~aros_sim.movements.reach_to_grasp`: reach, close, squeeze, take the weight;
- :mod:`~aros_sim.movements.transport`: lift, carry, insert, release, withdraw, settle;
- :mod:`~aros_sim.movements.return_home`: back to the park posture;
- :mod:`~aros_sim.movements.reach`: the hand to a pose in space;
- :mod:`~aros_sim.movements.handover`: one hand passes its object to the other;
- :mod:`~aros_sim.movements.choice`: the arm and the grasp chosen with the placement in
  view, and the regrasp.
"""

from aros_sim.movements import (
    handover,
    reach,
    reach_to_grasp,
    request,
    return_home,
    transport,
)

MOVEMENTS = {
    "request": request,
    "reach_to_grasp": reach_to_grasp,
    "transport": transport,
    "return_home": return_home,
    "reach": reach,
    "handover": handover,
}
