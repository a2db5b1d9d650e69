from collections import Counter
from itertools import pairwise

import pytest

from server.definition.loader import parse_study
from server.services.assignment import balanced_latin_square, individual_rewards
from tests.server.helpers import SMALL_STUDY


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 7])
def test_the_latin_square_is_balanced(n: int):
    rows = balanced_latin_square(n)
    assert len(rows) == (2 * n if n % 2 and n > 1 else n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for column in zip(*rows, strict=True):
        assert Counter(column) == Counter({c: len(rows) // n for c in range(n)})
    adjacent = Counter(pair for row in rows for pair in pairwise(row))
    if n > 1:
        assert set(adjacent.values()) == {len(rows) // n}
        assert len(adjacent) == n * (n - 1)


def test_rewards_are_drawn_per_participant_and_reproducible():
    definition = parse_study(SMALL_STUDY).definition
    draws = {individual_rewards(definition, seed) for seed in range(40)}
    assert len(draws) > 10
    for human, robot in draws:
        assert len(set(human)) == 3 and all(1 <= v <= 9 and v.is_integer() for v in human)
        assert sorted(robot) == sorted(human)
    assert individual_rewards(definition, 3) == individual_rewards(definition, 3)


def test_fixed_rewards_are_used_as_given():
    text = SMALL_STUDY.replace('mode = "sampled"\nseed = 7', 'mode = "fixed"\nvalues = [2, 4, 8]').replace(
        'mode = "permutation"', 'mode = "fixed"\nvalues = [8, 2, 4]'
    )
    definition = parse_study(text).definition
    assert individual_rewards(definition, 123) == ((2.0, 4.0, 8.0), (8.0, 2.0, 4.0))
