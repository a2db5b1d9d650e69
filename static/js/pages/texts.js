// The pages that are a study text and a decision: consent, instructions.

import { h, paragraphs } from "../dom.js";

function lockWhile(buttons) {
  for (const button of buttons) button.disabled = true;
}

/** Welcome and consent. */
export function renderConsent(view, session) {
  const agree = h("button.primary", { type: "button", text: "I agree to take part" });
  const refuse = h("button.secondary", { type: "button", text: "I do not agree" });
  const answer = (consent) => {
    lockWhile([agree, refuse]);
    session.advance(() => session.api.consent(consent));
  };
  agree.addEventListener("click", () => answer(true));
  refuse.addEventListener("click", () => answer(false));
  return h(
    "section.page.reading",
    {},
    h("h1", { text: "Welcome" }),
    h("div.study-text", {}, paragraphs(view.text)),
    h("div.actions", {}, agree, refuse),
  );
}

function controlsGuide() {
  return h(
    "aside.guide",
    { "aria-label": "How to play" },
    h("h2", { text: "How you play" }),
    h(
      "ul",
      {},
      h("li", { text: "You control the LEFT arm. Your robot partner is the RIGHT arm." }),
      h("li", { text: "Each step, click the object you want to clear, or press \u201cWait this step\u201d." }),
      h("li", { text: "Your choice locks; then both choices are shown together and the arms move." }),
      h("li", { text: "Big boxes are heavy: they move only if both arms choose them in the same step." }),
      h("li", { text: "Small round objects are light: one arm can clear them alone." }),
      h("li", { text: "The keyboard works too: Tab to an object or to Wait, then press Enter." }),
    ),
  );
}

/** The instructions, then the first training task. */
export function renderInstructions(view, session) {
  const start = h("button.primary", { type: "button", text: "Start the first training task" });
  start.addEventListener("click", () => {
    lockWhile([start]);
    session.advance(() => session.api.instructions());
  });
  return h(
    "section.page.reading",
    {},
    h("h1", { text: "How the game works" }),
    h("div.study-text", {}, paragraphs(view.text)),
    controlsGuide(),
    h("div.actions", {}, start),
  );
}
