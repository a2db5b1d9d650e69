// The experimenter API. The token lives in this tab's sessionStorage only and goes out as
// `Authorization: Bearer ...` (a browser never attaches it by itself, so no other page can use it).

const KEY = "icpl-experimenter-token";

export class Unauthorized extends Error {}

export function token() {
  return sessionStorage.getItem(KEY);
}

export function setToken(value) {
  if (value) sessionStorage.setItem(KEY, value);
  else sessionStorage.removeItem(KEY);
}

async function send(method, path, body) {
  const headers = { Authorization: `Bearer ${token() ?? ""}` };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const response = await fetch(path, { method, headers, cache: "no-store", body: body === undefined ? undefined : JSON.stringify(body) });
  if (response.status === 401) throw new Unauthorized("the experimenter token is missing or wrong");
  if (!response.ok) {
    let detail = `the server answered ${response.status}`;
    try {
      detail = (await response.json()).detail ?? detail;
    } catch {
      /* not JSON: keep the status */
    }
    throw new Error(detail);
  }
  return response;
}

/** GET a JSON answer. */
export async function get(path) {
  return (await send("GET", path)).json();
}

/** POST a JSON body; the JSON answer. */
export async function post(path, body) {
  return (await send("POST", path, body)).json();
}

/** Download a file behind the token (fetched, then saved from a temporary blob address). */
export async function download(path, filename) {
  const blob = await (await send("GET", path)).blob();
  const address = URL.createObjectURL(blob);
  const link = Object.assign(document.createElement("a"), { href: address, download: filename });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(address), 10_000);
}
