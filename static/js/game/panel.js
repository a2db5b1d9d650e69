// The side panel: where the participant is (round and step), the team's running score, and the
// points each object type is worth to each agent (which is also the legend of colours and shapes).

import { h, signed } from "../dom.js";
import { swatch, typeTags } from "./scene.js";

function roundLabel(task) {
  if (task.kind === "training") return task.round === 0 ? "Training round" : `Training round, attempt ${task.round + 1}`;
  return `Round ${task.round + 1} of ${task.rounds}`;
}

function rewardsTable(task) {
  const rows = task.object_types.filter((type) => type.start > 0).map((type) =>
    h(
      "tr",
      { dataset: { type: String(type.index) } },
      h("th", { scope: "row" }, swatch(type), h("span.type-label", {}, h("span", { text: type.name }), h("small", { text: typeTags(type).join(" \u00b7 ") }))),
      h("td", { text: signed(type.your_reward) }),
      h("td", { text: signed(type.robot_reward) }),
    ),
  );
  return h(
    "table.rewards",
    {},
    h("caption", { text: "Points for clearing one object" }),
    h("thead", {}, h("tr", {}, h("th", { scope: "col", text: "Object" }), h("th", { scope: "col", text: "You get" }), h("th", { scope: "col", text: `${task.partner_label} gets` }))),
    h("tbody", {}, rows),
  );
}

/**
 * Build the panel for a task.
 * @returns {{element: HTMLElement, update: (task: object) => void, setScore: (value: number) => void}}
 */
export function createPanel(task) {
  const where = h("p.where");
  const score = h("p.score");
  const earlier = h("p.earlier");
  const rules = task.rules;
  const element = h(
    "aside.panel",
    { "aria-label": "Score and points" },
    h(
      "section.box",
      {},
      where,
      h("p.hint", { text: `At most ${task.horizon} steps per round.` }),
      h("h2", { text: "Team score this round" }),
      score,
      earlier,
    ),
    h(
      "section.box",
      {},
      rewardsTable(task),
      h("p.rules", { text: `Team task: ${signed(rules.per_object)} for every object cleared, ${signed(rules.step_cost)} for every step.` }),
      h("p.hint", { text: "Team score = task points + your points + the robot's points. The robot does not know your points." }),
    ),
  );

  function update(next) {
    where.textContent = `${roundLabel(next)} \u00b7 step ${next.step + 1}`;
    setScore(next.score);
    earlier.textContent = next.round_scores.length
      ? `Earlier rounds: ${next.round_scores.map((s, i) => `round ${i + 1}: ${signed(s)}`).join(", ")}`
      : "";
  }

  /** Show the round's team score (also after its last step, before the next view is shown). */
  function setScore(value) {
    score.textContent = signed(value);
  }

  update(task);
  return { element, update, setScore };
}
