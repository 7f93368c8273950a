// Tiny DOM helpers. Text always goes in as text nodes (never innerHTML), so job names, error
// messages and spec values from the API cannot inject markup.

const SVG_NS = "http://www.w3.org/2000/svg";
const PROPS = new Set(["value", "checked", "selected", "disabled", "indeterminate", "hidden"]);

function setAttrs(el, attrs) {
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") el.setAttribute("class", value);
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (key === "style" && typeof value === "object") Object.assign(el.style, value);
    else if (key.startsWith("on") && typeof value === "function") {
      el.addEventListener(key.slice(2).toLowerCase(), value);
    } else if (PROPS.has(key)) el[key] = value;
    else el.setAttribute(key, value === true ? "" : String(value));
  }
}

export function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

/** An HTML element: h("button", {class: "primary", onclick}, "Submit"). */
export function h(tag, attrs, ...children) {
  const el = document.createElement(tag);
  setAttrs(el, attrs);
  return append(el, children);
}

/** An SVG element. */
export function s(tag, attrs, ...children) {
  const el = document.createElementNS(SVG_NS, tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    el.setAttribute(key, String(value));
  }
  return append(el, children);
}

export function clear(el) {
  while (el.firstChild) el.firstChild.remove();
  return el;
}

/** Start a view (an object with start() and destroy()); returns the function that ends it. */
export function mount(view) {
  view.start();
  return () => view.destroy();
}

/** A page's view: it draws into `root` from start() until destroy(); once destroyed, an answer
 *  still on its way is dropped (`destroyed`) and no timer of repeat() fires again. */
export class View {
  constructor(root) {
    this.root = root;
    this.destroyed = false;
    this.timer = null;
  }

  destroy() {
    this.destroyed = true;
    clearTimeout(this.timer);
  }

  /** Run `step` (async) now, and again after the delay in ms it returns (null: stop), until the
   *  view is destroyed; a call replaces the run already scheduled. */
  async repeat(step) {
    clearTimeout(this.timer);
    if (this.destroyed) return;
    const delay = await step();
    if (delay !== null && !this.destroyed) this.timer = setTimeout(() => this.repeat(step), delay);
  }
}

let uid = 0;
/** A document-unique id with a readable prefix. */
export function uniqueId(prefix = "id") {
  uid += 1;
  return `${prefix}-${uid}`;
}

/** Call fn at most once per `ms` after the last call (trailing edge). */
export function debounce(fn, ms) {
  let timer = null;
  const wrapped = (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => fn(...args), ms);
  };
  wrapped.cancel = () => clearTimeout(timer);
  wrapped.flush = (...args) => {
    clearTimeout(timer);
    fn(...args);
  };
  return wrapped;
}

/** Save text as a file through a temporary object URL (no network request). */
export function saveText(text, filename, type = "application/json") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: filename, hidden: true });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
