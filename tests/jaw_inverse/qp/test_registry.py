"""jaw_inverse.qp.registry: backend names, unknown settings named, settings forwarded to the backend."""
from __future__ import annotations

import pytest

from jaw_inverse.errors import (
    SettingError,
    SolverNotFound,
)
from jaw_inverse.qp.active_set import ActiveSetSolver
from jaw_inverse.qp.daqp_backend import DaqpSolver
from jaw_inverse.qp.osqp_backend import OsqpSolver, RefinedOsqpSolver
from jaw_inverse.qp.registry import SOLVERS, make_solver


def test_registry() -> None:
    assert set(SOLVERS) == {'daqp', 'osqp', 'osqp_refined', 'active_set'}
    assert isinstance(make_solver('daqp', 3), DaqpSolver)
    assert isinstance(make_solver('osqp', 3), OsqpSolver)
    assert isinstance(make_solver('osqp_refined', 3), RefinedOsqpSolver)
    assert isinstance(make_solver('active_set', 3), ActiveSetSolver)
    with pytest.raises(SolverNotFound, match=r"^no QP solver named 'qpoases'; available: "
                                             r"daqp, osqp, osqp_refined, active_set$"):
        make_solver('qpoases', 3)
    with pytest.raises(KeyError):
        make_solver('qpoases', 3)


@pytest.mark.parametrize('name', sorted(SOLVERS))
def test_unknown_setting_is_named(name: str) -> None:
    with pytest.raises(SettingError, match='bogus_tol'):
        make_solver(name, 3, bogus_tol=1.0)
    with pytest.raises(SettingError, match='n must be a positive int; got 0'):
        make_solver(name, 0)


def test_backend_settings_are_forwarded() -> None:
    assert make_solver('daqp', 3, iter_limit=7)._model.settings['iter_limit'] == 7
    assert make_solver('osqp', 3, eps_abs=1e-4)._osqp.settings.eps_abs == 1e-4
    with pytest.raises(SettingError, match='osqp rejected the settings'):
        make_solver('osqp', 3, eps_abs='tight')
    with pytest.raises(SettingError, match='max_refine_iter must be >= 1; got 0'):
        make_solver('osqp_refined', 3, max_refine_iter=0)
