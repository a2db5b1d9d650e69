// The end of the session: the completion code (and the way back to the recruiter), or the
// page after declining consent.

import { h, paragraphs } from "../dom.js";

async function copy(code, button) {
  try {
    await navigator.clipboard.writeText(code);
    button.textContent = "Copied";
  } catch {
    button.textContent = "Select the code and copy it";
  }
}

function isWebAddress(url) {
  return typeof url === "string" && /^https?:\/\//i.test(url);
}

/** The completion page: thanks, the code, and the recruiter's link when the study names one. */
export function renderCompletion(view) {
  const { text, code, redirect_url: redirect } = view.completion;
  const copyButton = h("button.secondary", { type: "button", text: "Copy the code" });
  copyButton.addEventListener("click", () => copy(code, copyButton));
  return h(
    "section.page.reading",
    {},
    h("h1", { text: "Thank you, you are done" }),
    h("div.study-text", {}, paragraphs(text)),
    h(
      "div.code-box",
      {},
      h("p", { text: "Your completion code:" }),
      h("p.code", { id: "completion-code", text: code }),
      copyButton,
    ),
    isWebAddress(redirect)
      ? h(
          "p.actions",
          {},
          h("a.button.primary", { href: redirect, rel: "noreferrer", text: "Return to the study website" }),
        )
      : h("p", { text: "You may now close this page." }),
  );
}

/** After declining consent. */
export function renderDeclined(view) {
  return h("section.page.reading", {}, h("h1", { text: "Thank you" }), h("div.study-text", {}, paragraphs(view.text)));
}
