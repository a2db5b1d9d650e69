"""The study files the browser tests serve: the shipped pilot study and a hostile one."""

from __future__ import annotations

import tomllib

from server.settings import DEFAULT_STUDY

PILOT_STUDY = DEFAULT_STUDY.read_text()
"""The pilot study exactly as it ships."""

PILOT_PARTNERS = sorted(partner["label"] for partner in tomllib.loads(PILOT_STUDY)["partners"])
"""The labels of the pilot's robot partners (participants meet them in a counterbalanced order)."""

PAYLOAD = '<img src=x onerror="alert(1)">'
"""Script-like text: it pops a dialog if it ever reaches ``innerHTML``."""

SCRIPT = "<script>alert(2)</script>"

HOSTILE_STUDY = f"""
[study]
name = "hostile"
version = "1"
title = 'Title {PAYLOAD}'

[task]
preset = "paper"
rounds_per_partner = 1
layout = [1, 0, 1]
object_types = [
    {{ name = '{PAYLOAD}', heavy = true, fragile = true, color = "red" }},
    {{ name = '{SCRIPT}', heavy = true, fragile = false, color = "blue" }},
    {{ name = 'light {SCRIPT}', heavy = false, fragile = true, color = "orange" }},
]

[rewards.human]
mode = "sampled"
seed = 3

[rewards.robot]
mode = "permutation"

[[partners]]
key = "bal"
robot = "bal"
label = 'Robot {SCRIPT}'

[[training]]
title = 'Training {PAYLOAD}'
text = 'Text {SCRIPT} {PAYLOAD}'
layout = [0, 0, 1]
partner = "idle"
human_values = [5, 5, 5]
robot_values = [5, 5, 5]

[[training]]
title = 'Training two {SCRIPT}'
text = 'Lift {PAYLOAD}'
layout = [0, 1, 0]
partner = "joins-heavy"
human_values = [5, 5, 5]
robot_values = [5, 5, 5]

[[survey]]
key = "fluency"
text = 'Item {PAYLOAD}'
scale = 2
anchors = ['{SCRIPT}', '{PAYLOAD}']

[[questionnaire]]
key = "strategy"
text = 'Question {PAYLOAD}'
kind = "text"

[[questionnaire]]
key = "hand"
text = 'Choice {SCRIPT}'
kind = "choice"
choices = ['{PAYLOAD}', 'right']

[texts]
consent = 'Consent {PAYLOAD} {SCRIPT}'
instructions = 'Instructions {PAYLOAD}'
survey = 'Survey {SCRIPT}'
questionnaire = 'Questionnaire {PAYLOAD}'
completion = 'Completion {SCRIPT}'

[completion]
code = 'CODE-<b>bold</b>'
redirect_url = "https://example.org/done"
"""
"""Script-like text in every field a participant sees, in a study that takes a minute to finish."""
