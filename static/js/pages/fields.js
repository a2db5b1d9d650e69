// Form fields shared by the survey and the final questionnaire, and the drafts that keep a
// half-filled form (and its timings) across a reload.

import { h } from "../dom.js";

/**
 * A rating scale as native radio buttons (arrow keys move between them).
 * @param {string} name - the item key (the radio group's name).
 * @param {string} question - the item text (the fieldset's legend).
 * @param {number} scale - number of points.
 * @param {string[]} anchors - one label per point, or none.
 * @param {(value: number) => void} onChange
 */
export function ratingField(name, question, scale, anchors, onChange) {
  const options = [];
  for (let value = 1; value <= scale; value += 1) {
    const input = h("input", { type: "radio", name, value: String(value), required: true });
    input.addEventListener("change", () => onChange(value));
    const anchor = anchors[value - 1];
    options.push(
      h("label.point", {}, input, h("span.number", { text: String(value) }), anchor ? h("span.anchor", { text: anchor }) : null),
    );
  }
  const hint = anchors.length ? null : h("p.hint", { text: `1 = lowest, ${scale} = highest` });
  return h("fieldset.field.rating", { dataset: { item: name } }, h("legend", { text: question }), hint, h("div.scale", {}, options));
}

/** Mark the field of `key` as missing an answer (or clear the mark). */
export function markMissing(form, key, missing) {
  const field = form.querySelector(`[data-item="${CSS.escape(key)}"]`);
  field.classList.toggle("missing", missing);
  field.setAttribute("aria-invalid", String(missing));
}

/** Drafts in localStorage, keyed by participant and form, so a reload keeps what was typed. */
export function draft(token, form) {
  const key = `icpl-draft:${token}:${form}`;
  let stored = {};
  try {
    stored = JSON.parse(window.localStorage.getItem(key) ?? "{}") ?? {};
  } catch {
    stored = {};
  }
  return {
    values: stored,
    save(item, value, responseTimeMs) {
      stored[item] = { value, response_time_ms: responseTimeMs };
      try {
        window.localStorage.setItem(key, JSON.stringify(stored));
      } catch {
        // storage full or disabled: the form still works, only the draft is not kept
      }
    },
    clear() {
      window.localStorage.removeItem(key);
    },
  };
}
