"""One bot: a simulated human of ``study/`` playing a whole session the way a browser does.

The bot knows only what the page shows: the object types, both agents' rewards, the rules and
the layout. From them it builds the same decluttering game a person would reason about and acts
by the human model's policy. It answers the survey by ``server.bots.answers``; a model that likes
some partners more asks the experimenter's view which partner a block was. Its random choices are
seeded by ``(seed, bot, step)``, so a step retried after a lost reply is the same step with the
same action.
"""

from __future__ import annotations

import secrets
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from server.bots.answers import LikertModel
from server.bots.client import BotError, RetryingClient
from study.domains.decluttering import (
    DeclutterConfig,
    ObjectType,
    declutter_game,
    distinct_permutations,
    get_preset,
)
from study.game import ICPLGame
from study.humans import Human
from study.planning import optimal_return
from study.robots.base import Step
from study.robots.registry import make_human

STEP_RESPONSE_MS = (400.0, 2500.0)
LIKERT_RESPONSE_MS = (1500.0, 6000.0)
QUESTION_RESPONSE_MS = (2000.0, 9000.0)
"""The response times a bot reports (uniform in each range, ms): per step, per Likert item and per
final question. Placeholders, not measurements of people; ``icpl check-study`` takes their means as
its default pace and says so."""


@dataclass(frozen=True)
class BotConfig:
    """How bots play: the human model, its rationality ``β``, the seed, the run's label and pace."""

    human: str = "optimistic"
    beta: float = float("inf")
    seed: int = 0
    run: str = "bots"
    patience: float = 60.0
    paced: bool = False
    """Wait the response time a bot reports (``STEP_RESPONSE_MS``) before each step, as a person takes."""
    answers: tuple[tuple[str, str], ...] = ()
    """The comprehension check's answers by item key (a bot cannot read them off the page)."""
    likert: LikertModel = field(default_factory=LikertModel)
    """How the bot answers the survey after each partner (``server.bots.answers``)."""


@dataclass(frozen=True)
class BotResult:
    """A finished session."""

    index: int
    token: str
    public_id: str
    steps: int
    retries: int
    seconds: float
    completion_code: str


@dataclass
class _Block:
    index: int
    game: ICPLGame
    theta: int
    human: Human[Any]
    state: Any
    round: int
    optimum: float


def _block_game(task: dict[str, Any]) -> tuple[ICPLGame, int]:
    kinds = tuple(ObjectType(t["name"], heavy=t["heavy"], fragile=t["fragile"]) for t in task["object_types"])
    human = tuple(float(t["your_reward"]) for t in task["object_types"])
    robot = tuple(float(t["robot_reward"]) for t in task["object_types"])
    layout = tuple(int(t["start"]) for t in task["object_types"])
    return _game(kinds, human, robot, layout, task["rules"]["preset"])


@lru_cache(maxsize=256)
def _game(
    kinds: tuple[ObjectType, ...],
    human: tuple[float, ...],
    robot: tuple[float, ...],
    layout: tuple[int, ...],
    preset: str,
) -> tuple[ICPLGame, int]:
    """The game the page describes, and the human's own hypothesis in it (cached: bots share them)."""
    hypotheses = distinct_permutations(human)
    game = declutter_game(
        DeclutterConfig(human, robot, layout, hypotheses), preset=get_preset(preset), types=kinds
    )
    return game, hypotheses.index(human)


class Bot:
    """Plays one participant's session through ``client``; joins as a bot with the experimenter's token."""

    def __init__(self, client: RetryingClient, config: BotConfig, index: int, credential: str) -> None:
        self.client = client
        self.config = config
        self.index = index
        self.credential = credential
        self.block: _Block | None = None
        self.steps = 0
        self.last_fraction = 0.5
        self.public_id = ""
        self.trait = config.likert.trait(self._rng(4_000_000))

    def _rng(self, *key: int) -> np.random.Generator:
        return np.random.default_rng([self.config.seed, self.index, *key])

    def _enter(self, task: dict[str, Any]) -> _Block:
        if self.block is None or self.block.index != task["block"]:
            game, theta = _block_game(task)
            human = make_human(self.config.human, game, theta, beta=self.config.beta)
            state = human.start_round(human.initial_state())
            self.block = _Block(task["block"], game, theta, human, state, 0, optimal_return(game, theta))
        block = self.block
        if task["round"] != block.round:
            block.state = block.human.start_round(block.state)
            block.round = task["round"]
        return block

    def _step(self, token: str, task: dict[str, Any]) -> dict[str, Any]:
        block = self._enter(task)
        states = block.game.metadata["states"]
        assert isinstance(states, tuple)
        s = states.index(tuple(t["remaining"] for t in task["object_types"]))
        seq = int(task["open_step"])
        rng = self._rng(seq)
        policy = block.human.policy(block.state, s)
        action = int(rng.choice(block.game.n_human_actions, p=policy))
        if task["guide"] is not None:  # a training step: the page offers only the guided action
            action = int(task["guide"]["action"])
        body = {"action": action, "response_time_ms": float(rng.uniform(*STEP_RESPONSE_MS))}
        if self.config.paced:
            time.sleep(body["response_time_ms"] / 1000)
        outcome = self.client.post(f"/api/participants/{token}/steps/{seq}", body)
        result = outcome["result"]
        if result["human_action"] != action or result["seq"] != seq:
            raise BotError(f"step {seq}: the server stored another step or action")
        step = Step(s, result["robot_action"], action, states.index(tuple(result["counts_after"])))
        block.state = block.human.observe(block.state, step)
        self.steps += 1
        if result["round_over"] and task["kind"] == "partner":
            score = task["score"] + result["rewards"]["team"]
            self.last_fraction = max(0.0, score) / block.optimum if block.optimum > 0 else 0.5
        view: dict[str, Any] = outcome["view"]
        return view

    def _partner(self, block: int) -> str:
        """The key of the partner of ``block``, from the experimenter's view of this session."""
        detail = self.client.request(
            "GET",
            f"/api/experimenter/participants/{self.public_id}",
            headers={"Authorization": f"Bearer {self.credential}"},
        )
        for played in detail["blocks"]:
            if played["block"] == block:
                key: str = played["partner"]
                return key
        raise BotError(f"bot {self.index}: the session view has no block {block}")

    def _survey(self, token: str, survey: dict[str, Any]) -> dict[str, Any]:
        rng = self._rng(1_000_000 + survey["block"])
        model = self.config.likert
        partner = self._partner(survey["block"]) if model.shifts else ""
        answers = []
        for item in survey["items"]:
            latent = model.latent(item["scale"], self.last_fraction, partner, self.trait)
            answers.append(
                {
                    "item": item["key"],
                    "value": model.answer(item["scale"], latent, rng),
                    "response_time_ms": float(rng.uniform(*LIKERT_RESPONSE_MS)),
                }
            )
        view: dict[str, Any] = self.client.post(
            f"/api/participants/{token}/surveys/{survey['block']}", {"answers": answers}
        )
        return view

    def _comprehension(self, token: str, check: dict[str, Any]) -> dict[str, Any]:
        known = dict(self.config.answers)
        missing = [item["key"] for item in check["items"] if item["key"] not in known]
        if missing:
            raise BotError(
                f"bot {self.index}: no answer for the comprehension items {missing} (icpl bots --study)"
            )
        body = {
            "attempt": check["attempt"],
            "answers": [{"item": item["key"], "choice": known[item["key"]]} for item in check["items"]],
            "response_time_ms": float(self._rng(3_000_000 + check["attempt"]).uniform(8000, 30000)),
        }
        view: dict[str, Any] = self.client.post(f"/api/participants/{token}/comprehension", body)
        return view

    def _questionnaire(self, token: str, questionnaire: dict[str, Any]) -> dict[str, Any]:
        rng = self._rng(2_000_000)
        answers: list[dict[str, Any]] = []
        for item in questionnaire["items"]:
            value: str | int
            if item["kind"] == "number":
                low = int(item["minimum"] if item["minimum"] is not None else 0)
                high = int(item["maximum"] if item["maximum"] is not None else low + 50)
                value = int(rng.integers(low, min(high, low + 50) + 1))
            elif item["kind"] == "likert":
                value = int(rng.integers(1, item["scale"] + 1))
            elif item["kind"] == "choice":
                value = str(rng.choice(item["choices"]))
            else:
                value = "a simulated participant (bot)"
            answers.append(
                {
                    "item": item["key"],
                    "value": value,
                    "response_time_ms": float(rng.uniform(*QUESTION_RESPONSE_MS)),
                }
            )
        view: dict[str, Any] = self.client.post(
            f"/api/participants/{token}/questionnaire", {"answers": answers}
        )
        return view

    def play(self) -> BotResult:
        """Join, consent, train, play every partner, answer everything; the completion code at the end."""
        started = time.monotonic()
        pid = f"bot-{self.config.run}-{self.index}"
        # The bot draws its token, so a join retried after a lost reply resumes the same participant.
        body = {"kind": "bot", "prolific_pid": pid, "token": secrets.token_urlsafe(24)}
        joined = self.client.post("/api/participants", body, {"Authorization": f"Bearer {self.credential}"})
        token: str = joined["token"]
        view: dict[str, Any] = self.client.get(f"/api/participants/{token}")
        self.public_id = view["public_id"]
        for _ in range(10_000):
            stage = view["stage"]
            if stage == "complete":
                return BotResult(
                    self.index,
                    token,
                    view["public_id"],
                    self.steps,
                    self.client.retries,
                    time.monotonic() - started,
                    view["completion"]["code"],
                )
            view = self.advance(token, view)
        raise BotError(f"bot {self.index}: the session did not end")

    def advance(self, token: str, view: dict[str, Any]) -> dict[str, Any]:
        """Do what the page of ``view`` asks (one request) and return the next view."""
        stage = view["stage"]
        if stage == "consent":
            answer: dict[str, Any] = self.client.post(f"/api/participants/{token}/consent", {"consent": True})
            return answer
        if stage == "instructions":
            answer = self.client.post(f"/api/participants/{token}/instructions")
            return answer
        if stage in ("training", "play"):
            return self._step(token, view["task"])
        if stage == "comprehension":
            return self._comprehension(token, view["comprehension"])
        if stage == "survey":
            return self._survey(token, view["survey"])
        if stage == "questionnaire":
            return self._questionnaire(token, view["questionnaire"])
        raise BotError(f"bot {self.index}: unexpected stage {stage!r}")
