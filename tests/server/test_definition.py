import hashlib
from pathlib import Path

import pytest

from server.definition.loader import load_study, parse_study
from server.settings import DEFAULT_STUDY
from tests.server.helpers import SMALL_STUDY, write_study


def test_the_default_study_mirrors_the_pilot():
    study = load_study(DEFAULT_STUDY)
    definition = study.definition
    assert definition.task.rounds_per_partner == 3
    assert len(definition.task.object_types) == 3
    assert all(1 <= count <= 2 for count in definition.task.layout)
    assert len(definition.training) == 2
    assert [item.key for item in definition.survey] == ["fluency", "improvement", "affinity", "learned"]
    assert all(item.scale == 5 for item in definition.survey)
    assert definition.counterbalancing.scheme == "latin-square"
    assert definition.timing.estimated_minutes == 20
    assert [p.robot for p in definition.partners] == ["baisl", "bal", "pragped", "maxent"]
    assert study.hash == hashlib.sha256(DEFAULT_STUDY.read_bytes()).hexdigest()


def test_the_default_study_is_ready_for_prolific():
    definition = load_study(DEFAULT_STUDY).definition
    completion = definition.completion
    codes = [
        completion.code,
        completion.declined_code,
        completion.device_code,
        completion.comprehension_code,
        completion.timed_out_code,
    ]
    assert None not in codes and len(set(codes)) == 5
    assert completion.redirect_url == "https://app.prolific.com/submissions/complete?cc={code}"
    assert definition.timing.time_limit_minutes is not None
    assert len(definition.comprehension.items) >= 3 and definition.comprehension.max_failures == 2
    looks = definition.looks
    assert len({look.name for look in looks}) == len({look.color for look in looks}) == len(looks) >= 4
    assert len({look.arm for look in looks}) == len(looks)
    object_colors = {t.color for t in definition.task.object_types}
    assert not object_colors & {look.color for look in looks}


def _what_happened(types, before, robot: int, human: int, after) -> str:
    """The rule a step shows, read from its counts alone (independent of ``step_outcome``)."""
    k = len(types)
    if human == k:
        return "wait"
    removed = [b - a for b, a in zip(before, after, strict=True)]
    if types[human].heavy:
        return "joint lift" if robot == human and removed[human] == 1 else "heavy alone"
    if robot == human and before[human] == 1:
        return "contested"
    return "light"


def test_the_default_training_makes_each_rule_happen_exactly_once():
    definition = load_study(DEFAULT_STUDY).definition
    types = definition.task.object_types
    seen = []
    for i, training in enumerate(definition.training):
        scripted = [(step.you, step.partner) for step in training.steps]
        afters = definition.play(scripted, training.layout, "t")
        befores = [tuple(training.layout), *afters[:-1]]
        for (you, partner), before, after in zip(scripted, befores, afters, strict=True):
            human, robot = definition.action(you, "t"), definition.action(partner, "t")
            seen.append(_what_happened(types, before, robot, human, after))
        assert sum(afters[-1]) == 0, f"training {i} leaves objects"
    assert sorted(seen) == ["contested", "heavy alone", "joint lift", "wait"]


def test_the_hash_is_of_the_exact_bytes(tmp_path: Path):
    first = load_study(write_study(tmp_path, SMALL_STUDY, "a.toml"))
    second = load_study(write_study(tmp_path, SMALL_STUDY + "\n# a comment\n", "b.toml"))
    assert first.definition == second.definition
    assert first.hash != second.hash


def _broken(old: str, new: str) -> str:
    assert old in SMALL_STUDY
    return SMALL_STUDY.replace(old, new, 1)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (_broken('robot = "bal"', 'robot = "nosuchrobot"'), "unknown robot 'nosuchrobot'"),
        (_broken("params = { beta = 5.0 }", "params = { wings = 2 }"), "bad parameters for robot"),
        (_broken("layout = [1, 1, 1]", "layout = [1, 1]"), "layout has 2 counts for 3 object types"),
        (_broken('key = "bal-5"', 'key = "bal"'), "partner keys must be unique"),
        (_broken("rounds_per_partner = 3", "rounds_per_partner = 0"), "task.rounds_per_partner"),
        (_broken('preset = "paper"', 'preset = "nope"'), "unknown preset 'nope'"),
        (_broken('scheme = "latin-square"', 'scheme = "sorted"'), "counterbalancing.scheme"),
        (_broken("[study]", '[study]\ncolour = "blue"'), "study.colour: Extra inputs are not permitted"),
        (
            _broken(
                'you = "heavy sturdy", partner = "heavy sturdy"', 'you = "wait", partner = "heavy sturdy"'
            ),
            "training[1]: the steps must clear the table by the last one",
        ),
        (
            _broken('partner = "heavy sturdy", prompt = "Wait', 'partner = "flying", prompt = "Wait'),
            "training[1].steps[0].partner: 'flying' is neither 'wait' nor an object type",
        ),
        (
            _broken('you = "light fragile", partner = "wait"', 'you = "heavy fragile", partner = "wait"'),
            "training[0].steps[0].you: no 'heavy fragile' object is left",
        ),
        (_broken('{ name = "heavy sturdy"', '{ name = "Wait"'), "may not be called 'wait'"),
        (
            _broken('consent = "Do you agree?"', 'consent = "Takes {minutes}"'),
            "unknown placeholder {minutes}",
        ),
        (
            _broken('consent = "Do you agree?"', 'consent = "About {estimated_minutes} minutes"'),
            "{estimated_minutes} needs [timing] estimated_minutes",
        ),
        (_broken('consent = "Do you agree?"', 'consent = "A { brace"'), "a lone '{'"),
        (_broken('code = "TEST-CODE"', 'code = "TEST-CODE"\ndeclined_code = "TEST-CODE"'), "must differ"),
        (_broken('code = "TEST-CODE"', 'code = "TEST CODE"'), "completion.code"),
        (_broken("https://example.org/done", "javascript:alert(1)"), "http:// or https://"),
        (_broken("https://example.org/done", "https://example.org/{pid}"), "no other braces"),
        (
            SMALL_STUDY
            + '\n[comprehension]\n[[comprehension.items]]\nkey = "k"\ntext = "Q?"\n'
            + 'choices = ["a", "b"]\nanswer = "c"\nexplanation = "E."\n',
            "the answer 'c' is not one of its choices",
        ),
        (
            SMALL_STUDY + '\n[[looks]]\nname = "A"\ncolor = "#000000"\narm = "claw"\n',
            "4 partners need at least as many looks, not 1",
        ),
        (_broken('instructions = "Clear the table together."', ""), "give texts.instructions"),
        (_broken('mode = "sampled"', 'mode = "fixed"'), "mode 'fixed' needs 'values'"),
        ("[study\n", "not valid TOML"),
        (
            SMALL_STUDY + "\n[timing]\nestimated_minutes = 20\ntime_limit_minutes = 10\n",
            "time_limit_minutes (10.0) is below estimated_minutes (20.0)",
        ),
        (
            SMALL_STUDY + '\n[analysis]\ncontrasts = [["bal", "maxent"]]\n',
            "analysis.contrasts: 'maxent' is not a partner key",
        ),
        (SMALL_STUDY + '\n[analysis]\ncontrasts = [["bal", "bal"]]\n', "compares a partner with itself"),
        (
            SMALL_STUDY + '\n[analysis]\ncontrasts = [["bal", "baisl"], ["baisl", "bal"]]\n',
            "('baisl', 'bal') is listed twice",
        ),
        (
            SMALL_STUDY + '\n[analysis]\ncomposite = ["fluency", "fun"]\n',
            "analysis.composite: 'fun' is not a survey item",
        ),
        (SMALL_STUDY + "\n[analysis]\nalpha = 0.7\n", "analysis.alpha"),
        (SMALL_STUDY + '\n[analysis]\noutcome = "best"\n', "analysis.outcome"),
    ],
)
def test_every_mistake_is_a_clear_value_error(text: str, message: str):
    with pytest.raises(ValueError, match="study file") as error:
        parse_study(text, "test.toml")
    assert message in str(error.value)


def test_an_unreadable_file_is_a_value_error(tmp_path: Path):
    with pytest.raises(ValueError, match="cannot be read"):
        load_study(tmp_path / "missing.toml")


def test_the_planned_analysis_defaults_to_every_pair_and_every_item():
    definition = parse_study(SMALL_STUDY, "test.toml").definition
    assert definition.planned_contrasts() == [
        ("baisl", "bal"),
        ("baisl", "baisl-5"),
        ("baisl", "bal-5"),
        ("bal", "baisl-5"),
        ("bal", "bal-5"),
        ("baisl-5", "bal-5"),
    ]
    assert definition.composite_items() == ["fluency", "learned"]
    assert (definition.analysis.alpha, definition.analysis.outcome) == (0.05, "mean")


def test_the_planned_analysis_is_read_from_the_study_file():
    text = '\n[analysis]\ncontrasts = [["bal", "baisl"]]\noutcome = "final"\nparticipants = 24\n'
    definition = parse_study(SMALL_STUDY + text, "test.toml").definition
    assert definition.planned_contrasts() == [("bal", "baisl")]
    assert (definition.analysis.outcome, definition.analysis.participants) == ("final", 24)


def test_the_paper_literal_pilot_differs_from_the_shipped_one_only_in_the_robots_beta():
    # docs/experiments.md, "The pilot study file": the shipped pilot models the human with the
    # authors' β = 5 in BaISL and BaL; pilot-paper.toml keeps the paper's β = 1.
    shipped = load_study(DEFAULT_STUDY).definition
    paper = load_study(DEFAULT_STUDY.with_name("pilot-paper.toml")).definition
    betas = {p.key: p.params.get("beta") for p in shipped.partners}
    assert betas == {"baisl": 5.0, "bal": 5.0, "pragped": 1.0, "maxent": None}
    assert {p.key: p.params.get("beta") for p in paper.partners} == {**betas, "baisl": 1.0, "bal": 1.0}
    same = paper.model_copy(
        update={
            "study": shipped.study,
            "partners": [
                p.model_copy(update={"params": s.params})
                for p, s in zip(paper.partners, shipped.partners, strict=True)
            ],
        }
    )
    assert same == shipped
