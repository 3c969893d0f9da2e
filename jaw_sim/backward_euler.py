"""ArtiSynth's ``BackwardEuler`` step: the implicit velocity step without constraints, then a projection.

ArtiSynth's ``BackwardEuler`` integrator (the one its JawDemo ships with) does not put the
constraints into the implicit step, as :class:`jaw_sim.simulator.Simulator` (and ArtiSynth's
``ConstrainedBackwardEuler``) does. It first solves the implicit step of the free body::

    M^ u* = M u + h f^p + h A a            M^ = M - h D - h^2 K

and then projects ``u*`` onto the constraints with the mass matrix alone::

    [ M  -G^T ] [ u+  ]   [ M u* ]
    [ G   c I ] [ lam ] = [ g    ]      (one-sided rows: lam >= 0, complementary)

so frame damping and stiffness act on ``u*``, not on the constrained ``u+``: the step leaves a net
force ``(h D + h^2 K)(u* - u+) / h`` that no force of the model accounts for, and it shrinks with
``h`` (the reference README of ``jaw_sim/data/reference_artisynth`` measures it). The two steppers
agree when no constraint acts. :class:`BackwardEulerSimulator` is a drop-in
:class:`~jaw_sim.simulator.Simulator`; it exists to reproduce ArtiSynth's recorded JawDemo runs
(``jaw-lab validate``), not for the paper's runs.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from jaw_sim.contact import solve_contact
from jaw_sim.errors import SimulationError
from jaw_sim.evaluation import Evaluation
from jaw_sim.simulator import Simulator

Array = NDArray[np.float64]


class BackwardEulerSimulator(Simulator):
    """A :class:`~jaw_sim.simulator.Simulator` whose step is ArtiSynth's ``BackwardEuler`` (see the module).

    Same parameters; :meth:`step` returns the same record, its constraint forces the projection's
    impulses / h. :meth:`linearize` is the parent's (the constrained step's response), so a
    controller should not be run on this stepper.
    """

    def _solve_step(self, ev: Evaluation, active_wrench: Array,
                    M_hat: Array | None = None) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Unconstrained implicit velocity, then its mass-matrix projection onto the constraints."""
        h = self.h_s
        implicit = ev.M_hat if M_hat is None else M_hat
        try:
            u_free = np.linalg.solve(implicit, ev.rhs_free + h * active_wrench)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f't = {ev.state.t_s:.6f} s: implicit step matrix is singular ({err})') from err
        mass = ev.M_hat + h * ev.D + (h * h) * ev.K
        return solve_contact(mass, ev.G, mass @ u_free, ev.g, self.unilateral, self._active.copy(),
                             self._compliance, ev.state.t_s)
