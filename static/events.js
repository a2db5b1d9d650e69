// Tells the study server what happened to the participant's page, for the experimenter's
// events.csv: "load" or "reload" when the page is shown, "hidden"/"visible" when the tab is
// hidden or shown again, "blur"/"focus" when the window loses or regains focus.
// Self-contained: it reads the participant's token from the address (/p/<token>), sends each
// event once (POST /api/participants/<token>/events), never retries and never throws. A tiny
// rate limit keeps a flapping window from flooding the server: the same kind at most once a
// second, and at most MAX_EVENTS per page.

const MAX_EVENTS = 200;
const SAME_KIND_MS = 1000;

const match = location.pathname.match(/^\/p\/([A-Za-z0-9_-]{16,64})\/?$/);
const token = match ? match[1] : null;
const lastSent = new Map();
let sent = 0;

function send(kind) {
  if (!token || sent >= MAX_EVENTS) return;
  const now = Date.now();
  if (now - (lastSent.get(kind) ?? -Infinity) < SAME_KIND_MS) return;
  lastSent.set(kind, now);
  sent += 1;
  fetch(`/api/participants/${token}/events`, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ kind }),
    keepalive: true,
    cache: "no-store",
  }).catch(() => {});
}

function navigationKind() {
  const [entry] = performance.getEntriesByType("navigation");
  return entry && entry.type === "reload" ? "reload" : "load";
}

window.addEventListener("pageshow", (event) => send(event.persisted ? "visible" : navigationKind()));
document.addEventListener("visibilitychange", () => send(document.visibilityState === "hidden" ? "hidden" : "visible"));
window.addEventListener("blur", () => send("blur"));
window.addEventListener("focus", () => send("focus"));
