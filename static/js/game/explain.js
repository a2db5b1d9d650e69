// Sentences that say what a stored step did, read from its result (the counts before and after
// and both actions), so the participant sees why an object moved or did not.

import { signed } from "../dom.js";

/**
 * Which type each agent cleared in a step (null for nothing), read from the stored outcome.
 * `joint`: a heavy box lifted together (it counts for both); `contested`: both chose the last
 * light object of a type and the study's rule (`contested`: "robot" or "human") gave it to one.
 * @returns {{human: number|null, robot: number|null, joint: boolean, contested: boolean}}
 */
export function whoCleared(result, types, contested) {
  const { human_action: a_h, robot_action: a_r, counts_before: before, counts_after: after } = result;
  const removed = before.map((count, k) => count - after[k]);
  const same = a_h === a_r && a_h < types.length;
  if (same && types[a_h].heavy) {
    const lifted = removed[a_h] > 0 ? a_h : null;
    return { human: lifted, robot: lifted, joint: lifted !== null, contested: false };
  }
  if (same && removed[a_h] === 1) {
    const humanGotIt = contested === "human";
    return { human: humanGotIt ? a_h : null, robot: humanGotIt ? null : a_h, joint: false, contested: true };
  }
  const cleared = (a) => (a < types.length && !types[a].heavy && removed[a] > 0 ? a : null);
  return { human: cleared(a_h), robot: cleared(a_r), joint: false, contested: false };
}

function objectName(types, k) {
  return `${types[k].heavy ? "box" : "object"} \u201c${types[k].name}\u201d`;
}

function agentLine(who, action, cleared, types, other) {
  const subject = who === "you" ? "You" : who;
  if (action >= types.length) return `${subject} waited.`;
  if (cleared !== null) return `${subject} cleared the ${objectName(types, action)}.`;
  if (who === "you") {
    return `This box is heavy: both arms must choose it in the same step. ${other} did not, so it stayed.`;
  }
  return `${subject} reached for the heavy ${objectName(types, action)} alone: it needs both arms, so it stayed.`;
}

/**
 * What happened in a step: what each agent did, then the team's score for the step.
 * @returns {{lines: string[], heavyAlone: boolean}} `heavyAlone` when a heavy box did not move
 *   because only one arm chose it.
 */
export function explainStep(result, types, partner, contested) {
  const { human_action: a_h, robot_action: a_r } = result;
  const got = whoCleared(result, types, contested);
  const lines = [];
  if (got.joint) lines.push(`You and ${partner} lifted the heavy ${objectName(types, a_h)} together.`);
  else if (got.contested) {
    lines.push(`You both reached for the last ${objectName(types, a_h)}; ${got.human !== null ? "you" : partner} got it.`);
  } else {
    lines.push(agentLine("you", a_h, got.human, types, partner), agentLine(partner, a_r, got.robot, types, "You"));
  }
  const heavyAlone = !got.joint && [a_h, a_r].some((a) => a < types.length && types[a].heavy);
  const r = result.rewards;
  lines.push(`Team score for this step: ${signed(r.team)} (task ${signed(r.task)}, you ${signed(r.human)}, robot ${signed(r.robot)}).`);
  return { lines, heavyAlone };
}

/** The label of an action as the participant reads it. */
export function actionName(types, action) {
  return action < types.length ? types[action].name : "wait";
}
