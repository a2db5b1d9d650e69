"""The bots' survey answer model (``server.bots.answers``) and the ``icpl bots`` options that set it."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from server.bots.answers import LikertModel
from server.commands.bots import add_arguments, likert_model


def test_the_default_model_answers_by_the_last_rounds_score_alone():
    model = LikertModel()
    for fraction in (0.0, 0.37, 1.0):
        rng, naive = np.random.default_rng(5), np.random.default_rng(5)
        latent = model.latent(5, fraction, "any", model.trait(np.random.default_rng(1)))
        expected = int(np.clip(round(1 + 4 * fraction + naive.normal(0, 0.6)), 1, 5))
        assert model.answer(5, latent, rng) == expected


def test_the_latent_score_is_the_weighted_score_plus_the_shift_and_the_trait():
    model = LikertModel(shifts=(("c", 1.5),), performance=0.25, trait_sd=1.0)
    assert model.latent(7, 0.8, "c", -0.4) == pytest.approx(1 + 6 * (0.25 * 0.8 + 0.75 / 2) + 1.5 - 0.4)
    assert model.latent(7, 0.8, "a", 0.0) == pytest.approx(1 + 6 * (0.2 + 0.375))
    assert LikertModel(performance=0.0).latent(5, 0.9, "a", 0.0) == 3.0
    assert LikertModel(noise_sd=0.0).answer(5, 9.3, np.random.default_rng(0)) == 5


def test_a_shared_trait_makes_answers_agree_across_items():
    model = LikertModel(performance=0.0, trait_sd=1.0, noise_sd=0.5)
    rng = np.random.default_rng(3)
    pairs = []
    for _ in range(400):
        latent = model.latent(5, 0.5, "a", model.trait(rng))
        pairs.append((model.answer(5, latent, rng), model.answer(5, latent, rng)))
    assert np.corrcoef(np.array(pairs).T)[0, 1] > 0.6


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"performance": 1.5}, "performance must lie in"),
        ({"trait_sd": -1.0}, "trait_sd must be"),
        ({"noise_sd": float("nan")}, "noise_sd must be"),
        ({"shifts": (("a", 1.0), ("a", 2.0))}, "shifted twice"),
        ({"shifts": (("a", float("inf")),)}, "must be finite"),
    ],
)
def test_invalid_models_are_refused(kwargs: dict[str, object], message: str):
    with pytest.raises(ValueError, match=message):
        LikertModel(**kwargs)  # type: ignore[arg-type]


def _options(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(argv)


def test_icpl_bots_reads_the_model_from_its_options():
    model = likert_model(
        _options("--likert-shift", "c=1.5", "--likert-shift", "a=-0.5", "--likert-trait", "1")
    )
    assert model == LikertModel((("c", 1.5), ("a", -0.5)), 1.0, 1.0, 0.6)
    for bad in ("c", "=1", "c=x", "c=nan"):
        with pytest.raises(ValueError, match="PARTNER=POINTS"):
            likert_model(_options("--likert-shift", bad))
