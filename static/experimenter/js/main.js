// The dashboard's entry: sign in with the experimenter token, then the overview (#/) or one
// session (#/p/<public id>). Every text goes into the page through textContent (dom.js).

import { h } from "./dom.js";
import { Unauthorized, get, setToken, token } from "./api.js";
import { showOverview } from "./overview.js";
import { showSession } from "./session.js";

const app = document.getElementById("app");
const signOut = document.getElementById("sign-out");
let stop = () => {};

function signIn(message) {
  stop();
  signOut.hidden = true;
  const input = h("input", { type: "password", id: "token", autocomplete: "off", required: true });
  const status = h("p.error", { role: "alert", text: message ?? "" });
  const form = h(
    "form.sign-in",
    {},
    h("h1", { text: "Experimenter sign-in" }),
    h("label", { for: "token", text: "Experimenter token (printed by the first `icpl serve`, or `icpl db token --rotate`)" }),
    input,
    status,
    h("button.primary", { type: "submit", text: "Sign in" }),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    setToken(input.value.trim());
    try {
      await get("/api/experimenter/overview");
      route();
    } catch (error) {
      setToken(null);
      status.textContent = error instanceof Unauthorized ? "That token is not the experimenter's." : String(error.message);
    }
  });
  app.replaceChildren(form);
  input.focus();
}

function failed(error) {
  if (error instanceof Unauthorized) signIn("Please sign in again.");
  else app.replaceChildren(h("p.error", { role: "alert", text: `The dashboard could not load: ${error.message}` }));
}

function route() {
  stop();
  if (!token()) return signIn();
  signOut.hidden = false;
  const match = location.hash.match(/^#\/p\/([0-9a-f]{8,32})$/);
  stop = match ? showSession(app, match[1], failed) : showOverview(app, failed);
}

signOut.addEventListener("click", () => {
  setToken(null);
  location.hash = "#/";
  signIn();
});
window.addEventListener("hashchange", route);
route();
