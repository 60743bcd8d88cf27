"""The viewer's small page script: the 2-D workspace's mouse, and typed fields that commit on Enter.

viser's client is a 3-D scene whose left drag orbits the camera.  The
script below, sent once as an HTML element of the control panel, sets the
page's camera controls (the camera-controls instance viser exposes as
``window.__viserMutable.cameraControl``) to a 2-D drawing's: a left drag on
the background or a right drag anywhere pans, the wheel zooms about the
cursor, nothing orbits (the arrow keys,
which turn viser's camera, do nothing on the drawing).  It also

* commits a point's typed field on Enter or when it loses focus, by sending
  the field's text with :data:`COMMIT` appended (the server applies only
  committed text, so a half-typed ``-4`` never moves a point),
* holds the "Fine drag" checkbox while Shift is down (a drag moves the point
  by 0.1 of the mouse's motion),
* holds the canvas's resolution at the screen's (viser lowers it after slow
  frames, which changed the canvas's size in pixels as a window resize does:
  the server refitted the bike, undoing a pan, and resized the plots), and
* draws the drawing's labels (every label node under ``/bike``: the points'
  names, the ground captions, notes) as page text over the canvas, at their
  nodes' projected positions: a point's name also while the pointer is
  within :data:`HOVER_PX` of its marker, and no two labels overlap (a label
  that would is moved away from its anchor, below the one placed first).
  The scene draws those label nodes at zero size (see
  :mod:`linkage.viewer.scene`): the page's text is the only one shown.

It is a constant of this module: nothing of a bike file reaches the page as code (a label's
text is set as text, never as HTML).
"""

from __future__ import annotations

import html

__all__ = ["COMMIT", "FINE_LABEL", "HOVER_PX", "page_script_html"]

#: Appended by the page to a typed field's text when it is committed (U+2063 INVISIBLE SEPARATOR).
COMMIT = "\u2063"
#: The fine-drag checkbox's label (the page script finds it by this text).
FINE_LABEL = "Fine drag (Shift: 0.1x)"
#: A point's name is shown while the pointer is within this many CSS px of its marker.
HOVER_PX = 16.0

_SCRIPT = r"""
(() => {
  if (window.__linkageView) return;
  const view = window.__linkageView = {locked: false, fine: false};
  const COMMIT = "\u2063";
  function lock() {
    if (view.paused) return;
    // viser lowers the canvas's resolution after slow frames: its size in pixels then changes as if
    // the window were resized (the server would refit the bike, undoing a pan or a zoom, and resize
    // the plots); the resolution is held at the screen's
    const dev = window.__viserTestpoints && window.__viserTestpoints.devSettings;
    if (dev && dev.get && dev.get().fixedDpr !== window.devicePixelRatio) dev.set({fixedDpr: window.devicePixelRatio});
    view.dpr = dev && dev.get ? dev.get().fixedDpr : null;
    const m = window.__viserMutable, cc = m && m.cameraControl;
    if (!cc || !cc.constructor || !cc.constructor.ACTION) return;
    const A = cc.constructor.ACTION, mb = cc.mouseButtons, t = cc.touches;
    // left does nothing in camera-controls, so that a press on a handle drags the handle; the left
    // drag on the background pans through the pointer listeners below
    if (mb.left !== A.NONE) mb.left = A.NONE;
    if (mb.right !== A.TRUCK) mb.right = A.TRUCK;
    if (mb.middle !== A.DOLLY) mb.middle = A.DOLLY;
    if (mb.wheel !== A.DOLLY) mb.wheel = A.DOLLY;
    if (t.one !== A.TOUCH_TRUCK) t.one = A.TOUCH_TRUCK;
    if (t.two !== A.TOUCH_DOLLY_TRUCK) t.two = A.TOUCH_DOLLY_TRUCK;
    if (t.three !== A.TOUCH_TRUCK) t.three = A.TOUCH_TRUCK;
    if (cc.azimuthRotateSpeed !== 0) cc.azimuthRotateSpeed = 0;
    if (cc.polarRotateSpeed !== 0) cc.polarRotateSpeed = 0;
    if (cc.dollyToCursor !== true) cc.dollyToCursor = true;
    view.locked = true;
  }
  lock();
  setInterval(lock, 250);
  let from = null;
  document.addEventListener("pointerdown", (e) => {
    from = e.button === 0 && e.target instanceof HTMLCanvasElement ? [e.clientX, e.clientY] : null;
  }, true);
  window.addEventListener("pointermove", (e) => {
    if (from === null) return;
    if (!(e.buttons & 1)) { from = null; return; }
    const m = window.__viserMutable, cc = m && m.cameraControl, cam = m && m.camera;
    const at = [e.clientX, e.clientY];
    if (cc && cam && cc.enabled && m.canvas) {  // not while a handle is dragged (it holds the camera)
      const per = 2 * cc.distance * Math.tan(cam.fov * Math.PI / 360) / m.canvas.clientHeight;
      cc.truck(-(at[0] - from[0]) * per, -(at[1] - from[1]) * per, false);
    }
    from = at;
  }, true);
  window.addEventListener("pointerup", () => { from = null; }, true);
  const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
  function labelOf(el) {  // viser's text fields are not tied to their label: the label of their row
    const l = (el.labels && el.labels[0]) || el.closest(".mantine-Flex-root")?.querySelector("label");
    return l ? l.textContent.trim() : "";
  }
  function commit(el) {
    if (!(el instanceof HTMLInputElement) || el.type !== "text") return;
    if (!/^\S+ [xy] \(mm\)$/.test(labelOf(el)) || el.value.endsWith(COMMIT)) return;
    setter.call(el, el.value + COMMIT);
    el.dispatchEvent(new Event("input", {bubbles: true}));
  }
  function fine(on) {
    if (view.fine === on) return;
    for (const l of document.querySelectorAll("label")) {
      if (l.textContent.trim() !== FINE_LABEL) continue;
      const box = document.getElementById(l.htmlFor);
      if (box && box.checked !== on) box.click();
      view.fine = on;
    }
  }
  document.addEventListener("keydown", (e) => {
    if (e.key === "Enter") commit(e.target);
    if (e.key === "Shift") fine(true);
  }, true);
  document.addEventListener("keyup", (e) => { if (e.key === "Shift") fine(false); }, true);
  // the arrow keys turn viser's camera: on the drawing (not in a field or slider) they do nothing
  window.addEventListener("keydown", (e) => {
    const t = e.target;
    const field = t instanceof HTMLElement && (t.closest("input, textarea, select, [role=slider], [contenteditable]"));
    if (e.key.startsWith("Arrow") && !field) e.stopImmediatePropagation();
  }, true);
  window.addEventListener("blur", () => fine(false));
  document.addEventListener("focusout", (e) => commit(e.target), true);
  // --- the drawing's labels, as page text: every label node under /bike (drawn at zero size by the GPU)
  // is a box over the canvas at its node's projected position and anchor; a point's label shows while
  // the pointer is within HOVER_PX of its marker, too; labels are laid out so that no two overlap
  let mouse = null;
  window.addEventListener("pointermove", (e) => { mouse = [e.clientX, e.clientY]; }, true);
  document.addEventListener("pointerleave", () => { mouse = null; }, true);
  const boxes = new Map();
  function worldOf(m, name) {
    const ref = m.nodeRefFromName[name];
    if (ref) { const e = ref.matrixWorld.elements; return [e[12], e[13], e[14]]; }
    const parent = m.nodeRefFromName[name.slice(0, name.lastIndexOf("/"))], pose = m.nodePoseData?.[name];
    if (!parent || !pose) return null;  // a label node has no object of its own: its parent's, moved by its pose
    const e = parent.matrixWorld.elements, p = pose.position;
    return [0, 1, 2].map((i) => e[i] * p[0] + e[4 + i] * p[1] + e[8 + i] * p[2] + e[12 + i]);
  }
  function project(cam, rect, w) {
    const v = cam.matrixWorldInverse.elements, P = cam.projectionMatrix.elements;
    const q = [0, 1, 2].map((i) => v[i] * w[0] + v[4 + i] * w[1] + v[8 + i] * w[2] + v[12 + i]);
    const c = [0, 1, 3].map((i) => P[i] * q[0] + P[4 + i] * q[1] + P[8 + i] * q[2] + P[12 + i]);
    return c[2] > 0 ? [(c[0] / c[2] + 1) / 2 * rect.width, (1 - c[1] / c[2]) / 2 * rect.height] : null;
  }
  function labels() {
    const m = window.__viserMutable, tree = window.__viserSceneTree;
    if (!m || !m.canvas || !m.camera || !tree) return;
    const host = m.canvas.parentElement;
    let layer = host.querySelector(":scope > .linkage-labels");
    if (!layer) {
      layer = document.createElement("div");
      layer.className = "linkage-labels";
      layer.style.cssText = "position:absolute;inset:0;overflow:hidden;pointer-events:none;z-index:1";
      host.appendChild(layer);
    }
    const rect = m.canvas.getBoundingClientRect(), st = tree.getState(), cam = m.camera;
    let hovered = null, best = HOVER_PX;
    if (mouse) {
      for (const name of Object.keys(st)) {
        if (!name.startsWith("/bike/points/")) continue;
        const w = worldOf(m, name), at = w && project(cam, rect, w);
        const d = at ? Math.hypot(at[0] + rect.left - mouse[0], at[1] + rect.top - mouse[1]) : Infinity;
        if (d < best) { best = d; hovered = name.slice("/bike/points/".length); }
      }
    }
    view.hovered = hovered;
    const want = [];
    for (const [name, node] of Object.entries(st)) {
      if (!name.startsWith("/bike/") || node?.message?.type !== "LabelMessage") continue;
      const point = name.startsWith("/bike/labels/") ? name.slice("/bike/labels/".length) : null;
      const hover = point !== null && point === hovered;
      if (!(node.effectiveVisibility ?? node.visibility) && !hover) continue;
      const w = worldOf(m, name), at = w && project(cam, rect, w);
      if (at) want.push({name, at, text: node.message.props.text, anchor: node.message.props.anchor,
                         size: 12 * (node.message.props.font_screen_scale || 1), hover});
    }
    const placed = [];
    const seen = new Set();
    // the drawing's own labels first (ground, centre of mass), then notes and the points' names
    want.sort((a, b) => (a.name.startsWith("/bike/labels/") - b.name.startsWith("/bike/labels/"))
                        || a.name.localeCompare(b.name));
    for (const l of want) {
      seen.add(l.name);
      let el = boxes.get(l.name);
      if (!el) {
        el = document.createElement("div");
        el.className = "linkage-label";
        el.dataset.node = l.name;
        el.style.cssText = "position:absolute;white-space:nowrap;color:#000;background:rgba(255,255,255,0.85);" +
                           "padding:0 2px;border-radius:2px;font-family:sans-serif;line-height:1.25";
        layer.appendChild(el);
        boxes.set(l.name, el);
      }
      if (el.textContent !== l.text) el.textContent = l.text;
      el.style.fontSize = l.size + "px";
      el.style.display = "";
      el.dataset.hover = l.hover ? "1" : "0";
      const wd = el.offsetWidth, ht = el.offsetHeight;
      const [vert, horiz] = l.anchor.split("-");
      let x = l.at[0] - (horiz === "left" ? 0 : horiz === "right" ? wd : wd / 2);
      let y = l.at[1] - (vert === "top" ? 0 : vert === "bottom" ? ht : ht / 2);
      const away = vert === "bottom" ? -1 : 1;  // a label is moved away from its anchor, never onto it
      for (let k = 0; k < 50; k++) {
        const hit = placed.find((b) => x < b[2] && b[0] < x + wd && y < b[3] && b[1] < y + ht);
        if (!hit) break;
        y = away > 0 ? hit[3] + 1 : hit[1] - ht - 1;
      }
      placed.push([x, y, x + wd, y + ht]);
      el.style.left = x + "px";
      el.style.top = y + "px";
    }
    for (const [name, el] of boxes) if (!seen.has(name) && el.style.display !== "none") el.style.display = "none";
  }
  setInterval(labels, 40);
})();
"""


def page_script_html() -> str:
    """The HTML element that runs the page script once (an image that cannot load runs it as its error handler)."""
    script = _SCRIPT.replace("FINE_LABEL", repr(FINE_LABEL)).replace("HOVER_PX", repr(HOVER_PX))
    return f'<img alt="" src="data:," style="display:none" onerror="{html.escape(script, quote=True)}">'
