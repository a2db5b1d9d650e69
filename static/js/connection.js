// Sending with a visible retry. A request that fails without an answer (or with a "busy, retry"
// answer) is offered again, unchanged, behind a Retry button; the server treats a repeat of the
// same request as the same request, so a move is never applied twice.

import { h } from "./dom.js";

const banner = () => document.getElementById("connection");

function offerRetry(message) {
  return new Promise((resolve) => {
    const button = h("button.primary", { type: "button", text: "Retry", on: { click: () => finish() } });
    const finish = () => {
      banner().replaceChildren();
      banner().hidden = true;
      resolve();
    };
    banner().replaceChildren(h("p", { text: message }), button);
    banner().hidden = false;
    button.focus();
  });
}

/**
 * Run `send` until it succeeds, offering a Retry after every retryable failure.
 * @param {() => Promise<any>} send - makes the request (called again, unchanged, on retry).
 * @returns {Promise<any>} the answer; a non-retryable ApiError is thrown to the caller.
 */
export async function persist(send) {
  for (;;) {
    try {
      return await send();
    } catch (error) {
      if (!error.retryable) throw error;
      const what = error.status ? "The server is busy." : "The connection to the server was lost.";
      await offerRetry(`${what} Nothing you did is lost: press Retry to send your last answer again.`);
    }
  }
}
