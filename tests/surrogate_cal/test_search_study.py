"""The persistent Optuna study (surrogate_cal.chain.search.optuna_search with a storage): a rerun of the
same problem resumes it; a changed target or a refitted surrogate starts another study, so no
trial value computed against the old problem ranks the new solutions (it did: a paper-preset
rerun with a new sliding target returned the old target's solution first)."""

import numpy as np
import optuna

from surrogate_cal.chain.search import optuna_search, problem_digest


def _pred(a=15.0, b=3.0):
    return {"sliding": lambda X: a + b * np.atleast_2d(X)[:, 0]}


def _run(tmp_path, target, pred=None, trials=40):
    storage = f"sqlite:///{tmp_path / 'optuna.sqlite'}"
    return optuna_search(pred or _pred(), {"sliding": (target, 0.1)}, ["x"], trials, 0, "tpe", storage, "s")


def test_a_changed_target_starts_a_new_study(tmp_path):
    first = _run(tmp_path, 15.2)
    second = _run(tmp_path, 16.5)
    assert abs(first[0].coded[0] - 0.2 / 3) < 0.05
    assert abs(second[0].coded[0] - 1.5 / 3) < 0.05  # not the 15.2 solution
    storage = f"sqlite:///{tmp_path / 'optuna.sqlite'}"
    assert len(optuna.get_all_study_summaries(storage)) == 2


def test_the_same_problem_resumes_and_a_refit_does_not(tmp_path):
    _run(tmp_path, 15.6)
    _run(tmp_path, 15.6)  # resumed: no new study, no new trials
    storage = f"sqlite:///{tmp_path / 'optuna.sqlite'}"
    summaries = optuna.get_all_study_summaries(storage)
    assert len(summaries) == 1 and summaries[0].n_trials == 40
    _run(tmp_path, 15.6, pred=_pred(15.1))  # the surrogate changed
    assert len(optuna.get_all_study_summaries(storage)) == 2


def test_problem_digest_depends_on_what_the_objective_reads():
    base = problem_digest(_pred(), {"sliding": (15.6, 0.1)}, ["x"], "tpe", 0)
    assert base == problem_digest(_pred(), {"sliding": (15.6, 0.1)}, ["x"], "tpe", 0)
    for other in (problem_digest(_pred(), {"sliding": (15.6, 0.2)}, ["x"], "tpe", 0),
                  problem_digest(_pred(), {"sliding": (15.6, 0.1)}, ["x"], "cmaes", 0),
                  problem_digest(_pred(), {"sliding": (15.6, 0.1)}, ["x"], "tpe", 1),
                  problem_digest(_pred(b=3.1), {"sliding": (15.6, 0.1)}, ["x"], "tpe", 0)):
        assert other != base
