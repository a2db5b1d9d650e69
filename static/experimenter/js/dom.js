// The dashboard builds its DOM with the participant page's helpers: elements from data with
// textContent only, never from HTML strings.

export { h, svg } from "../../js/dom.js";
