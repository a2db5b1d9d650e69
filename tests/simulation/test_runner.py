"""The runner: every configuration once, in order, the same on one process as on several."""

import dataclasses

from server.simulation import runner
from study.experiments import configurations, get_experiment, run_configuration, settings_for


def maxent_settings(configs=4):
    experiment = get_experiment("figures2-3")
    settings = settings_for(experiment, robots=("maxent", "bal"), humans=("optimistic",), rounds=3)
    return dataclasses.replace(settings, configs=configs, robot_betas=(1.0,))


def test_two_processes_each_with_its_fit_store_play_as_one_process_does():
    settings = maxent_settings()
    configs = configurations(settings)
    alone = tuple(run_configuration(settings, i, c) for i, c in enumerate(configs))
    assert runner.run_all(settings, configs, workers=1) == alone
    assert runner.run_all(settings, configs, workers=2) == alone


def test_a_worker_keeps_the_fit_store_of_the_run_it_plays_and_only_that_one(monkeypatch):
    stores = []
    monkeypatch.setattr(runner, "run_configuration", lambda s, i, c, store: stores.append(store))
    monkeypatch.setattr(runner, "_stores", {})
    first, second = maxent_settings(), maxent_settings(configs=5)
    for settings in (first, first, second, first):
        runner._play(settings, 0, None)
    assert stores[0] is stores[1]
    assert stores[2] is not stores[0] and stores[3] not in (stores[0], stores[2])
    assert len(runner._stores) == 1
