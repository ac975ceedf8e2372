// The boards of the page, drawn as SVG: one renderer per board view "kind" (docs/web.md).
//
// renderBoard(container, view, options) replaces the container's content with the board and returns the
// <svg>. Every square a person can click carries data-square="<id>" (the ids of docs/web.md: "a3", "13",
// "p13", "bar0", "off1"). No server string is ever parsed as HTML: text goes in with textContent.
//
// options = {
//   viewer: 0|1,                 the side drawn at the bottom
//   names: [name0, name1],       shown beside the board (backgammon) / in titles
//   selectable: Set<id>,         squares a click may pick as a source (outlined)
//   selected: id | null,         the picked source
//   targets: Set<id>,            legal destinations (a dot, lichess style)
//   last: [[from, to], ...],     the last move (highlighted squares, a faint arrow)
//   arrows: [{steps, cls, id}],  extra arrows (hint: "hint-arrow", analysis: id "best-move-arrow")
//   onSquare: (id) => void,      a click on a square
// }

const SVG = "http://www.w3.org/2000/svg";

function el(tag, attrs, parent) {
  const node = document.createElementNS(SVG, tag);
  if (attrs) {
    for (const [k, v] of Object.entries(attrs)) {
      if (v !== undefined && v !== null) node.setAttribute(k, String(v));
    }
  }
  if (parent) parent.appendChild(node);
  return node;
}

function text(parent, x, y, content, attrs = {}) {
  const t = el("text", { x, y, ...attrs }, parent);
  t.textContent = String(content);
  return t;
}

function svgRoot(container, width, height, kind, label) {
  container.replaceChildren();
  const svg = el("svg", {
    viewBox: `0 0 ${width} ${height}`,
    class: `board board-${kind}`,
    role: "img",
    "aria-label": label,
    preserveAspectRatio: "xMidYMid meet",
  });
  const defs = el("defs", null, svg);
  for (const [name, colour] of [
    ["last", "#e8a33d"],
    ["hint", "#2f7de1"],
    ["best", "#1a9e4b"],
  ]) {
    const m = el(
      "marker",
      { id: `head-${name}`, viewBox: "0 0 10 10", refX: 5, refY: 5, markerWidth: 3.2, markerHeight: 3.2, orient: "auto-start-reverse" },
      defs,
    );
    el("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: colour }, m);
  }
  const grad = el("radialGradient", { id: "shine", cx: "35%", cy: "30%", r: "75%" }, defs);
  el("stop", { offset: "0%", "stop-color": "#ffffff", "stop-opacity": 0.55 }, grad);
  el("stop", { offset: "60%", "stop-color": "#ffffff", "stop-opacity": 0.05 }, grad);
  el("stop", { offset: "100%", "stop-color": "#000000", "stop-opacity": 0.15 }, grad);
  container.appendChild(svg);
  return svg;
}

function clickable(g, id, options) {
  g.setAttribute("data-square", id);
  g.classList.add("square");
  if (options.selectable && options.selectable.has(id)) g.classList.add("selectable");
  if (options.targets && options.targets.has(id)) g.classList.add("target");
  if (options.selected === id) g.classList.add("selected");
  if (options.onSquare) {
    g.addEventListener("click", (ev) => {
      ev.stopPropagation();
      options.onSquare(id);
    });
  }
}

function lastSquares(steps) {
  const out = new Set();
  for (const [a, b] of steps || []) {
    if (a !== null && a !== undefined) out.add(String(a));
    if (b !== null && b !== undefined) out.add(String(b));
  }
  return out;
}

// Arrows between square anchors; `anchor(id)` gives {x, y} or null. One <g> per arrow set.
function drawArrows(svg, anchor, sets, width) {
  const layer = el("g", { class: "arrows", "pointer-events": "none" }, svg);
  for (const set of sets) {
    if (!set || !set.steps || !set.steps.length) continue;
    const g = el("g", { class: `arrow-set ${set.cls || ""}` }, layer);
    if (set.id) g.setAttribute("id", set.id);
    const head = set.cls && set.cls.includes("hint") ? "hint" : set.cls && set.cls.includes("best") ? "best" : "last";
    for (const [from, to] of set.steps) {
      const b = to === null || to === undefined ? null : anchor(String(to), from === null ? null : String(from));
      if (!b) continue;
      const a = from === null || from === undefined ? null : anchor(String(from), null);
      if (!a) {
        if (head !== "last") el("circle", { cx: b.x, cy: b.y, r: width * 3, class: "arrow-dot" }, g);
        continue;
      }
      const dx = b.x - a.x;
      const dy = b.y - a.y;
      const len = Math.hypot(dx, dy) || 1;
      const shorten = Math.min(width * 2.2, len / 3);
      const ex = b.x - (dx / len) * shorten;
      const ey = b.y - (dy / len) * shorten;
      el("line", { x1: a.x, y1: a.y, x2: ex, y2: ey, "stroke-width": width, "marker-end": `url(#head-${head})`, class: "arrow" }, g);
    }
  }
  return layer;
}

// ---------------------------------------------------------------- tic-tac-toe

function renderTicTacToe(container, view, options) {
  const S = 100;
  const M = 14;
  const size = 3 * S + 2 * M;
  const svg = svgRoot(container, size, size, "tictactoe", "tic-tac-toe board");
  el("rect", { x: 0, y: 0, width: size, height: size, rx: 14, class: "ttt-bg" }, svg);
  const ids = view.ids || ["a3", "b3", "c3", "a2", "b2", "c2", "a1", "b1", "c1"];
  const last = lastSquares(options.last);
  const centre = {};
  ids.forEach((id, i) => {
    const r = Math.floor(i / 3);
    const c = i % 3;
    const x = M + c * S;
    const y = M + r * S;
    centre[id] = { x: x + S / 2, y: y + S / 2 };
    const g = el("g", { class: "ttt-cell" }, svg);
    el("rect", { x: x + 3, y: y + 3, width: S - 6, height: S - 6, rx: 8, class: last.has(id) ? "cell-bg last" : "cell-bg" }, g);
    const mark = (view.cells || [])[i] || "";
    if (mark === "X") {
      const p = 24;
      el("line", { x1: x + p, y1: y + p, x2: x + S - p, y2: y + S - p, class: "ttt-x" }, g);
      el("line", { x1: x + S - p, y1: y + p, x2: x + p, y2: y + S - p, class: "ttt-x" }, g);
    } else if (mark === "O") {
      el("circle", { cx: x + S / 2, cy: y + S / 2, r: S / 2 - 24, class: "ttt-o" }, g);
    } else if (mark) {
      text(g, x + S / 2, y + S / 2 + 12, mark, { class: "ttt-other", "text-anchor": "middle" });
    }
    if (options.targets && options.targets.has(id)) el("circle", { cx: x + S / 2, cy: y + S / 2, r: 9, class: "target-dot" }, g);
    text(g, x + 8, y + 18, id, { class: "coord" });
    clickable(g, id, options);
  });
  for (let k = 1; k < 3; k++) {
    el("line", { x1: M + k * S, y1: M + 6, x2: M + k * S, y2: M + 3 * S - 6, class: "ttt-grid" }, svg);
    el("line", { x1: M + 6, y1: M + k * S, x2: M + 3 * S - 6, y2: M + k * S, class: "ttt-grid" }, svg);
  }
  // three in a row: struck through
  const cells = view.cells || [];
  const LINES = [[0, 1, 2], [3, 4, 5], [6, 7, 8], [0, 3, 6], [1, 4, 7], [2, 5, 8], [0, 4, 8], [2, 4, 6]];
  for (const [a, , c] of LINES.filter(([a, b, c]) => cells[a] && cells[a] === cells[b] && cells[a] === cells[c])) {
    const p = centre[ids[a]];
    const q = centre[ids[c]];
    const dx = (q.x - p.x) * 0.15;
    const dy = (q.y - p.y) * 0.15;
    el("line", { x1: p.x - dx, y1: p.y - dy, x2: q.x + dx, y2: q.y + dy, class: "ttt-win", "pointer-events": "none" }, svg);
  }
  drawArrows(svg, (id) => centre[id] || null, options.arrows || [], 7);
  return svg;
}

// ---------------------------------------------------------------- checkers

// Standard numbering: 1 = b8 ... 4 = h8, 5 = a7 ... 32 = g1 (White's view, Black on 1-12 at the top).
export function checkersCoords(n) {
  const k = Number(n) - 1;
  const r = Math.floor(k / 4);
  const i = k % 4;
  return { r, c: r % 2 === 0 ? 2 * i + 1 : 2 * i };
}

function checkersSquareAt(r, c) {
  if (r < 0 || r > 7 || c < 0 || c > 7 || (r + c) % 2 === 0) return null;
  return String(r * 4 + (r % 2 === 0 ? (c - 1) / 2 : c / 2) + 1);
}

function crown(g, cx, cy, s, cls) {
  const w = s * 0.95;
  const h = s * 0.55;
  const x0 = cx - w / 2;
  const y0 = cy + h / 2;
  const d = [
    `M ${x0} ${y0}`,
    `L ${x0 - w * 0.05} ${y0 - h}`,
    `L ${x0 + w * 0.25} ${y0 - h * 0.45}`,
    `L ${cx} ${y0 - h * 1.15}`,
    `L ${x0 + w * 0.75} ${y0 - h * 0.45}`,
    `L ${x0 + w * 1.05} ${y0 - h}`,
    `L ${x0 + w} ${y0}`,
    "Z",
  ].join(" ");
  el("path", { d, class: cls }, g);
  el("rect", { x: x0, y: y0 + s * 0.06, width: w, height: s * 0.12, rx: 1.5, class: cls }, g);
}

function renderCheckers(container, view, options) {
  const S = 56;
  const M = 22;
  const size = 8 * S + 2 * M;
  const flip = options.viewer === 0; // Black (player 0) at the bottom: turn the board round
  const svg = svgRoot(container, size, size, "checkers", "checkers board");
  el("rect", { x: 0, y: 0, width: size, height: size, rx: 8, class: "ck-frame" }, svg);
  const last = lastSquares(options.last);
  const centre = {};
  const pos = (r, c) => (flip ? { x: M + (7 - c) * S, y: M + (7 - r) * S } : { x: M + c * S, y: M + r * S });
  for (let r = 0; r < 8; r++) {
    for (let c = 0; c < 8; c++) {
      if ((r + c) % 2 === 0) {
        const { x, y } = pos(r, c);
        el("rect", { x, y, width: S, height: S, class: "ck-light" }, svg);
      }
    }
  }
  const files = "abcdefgh";
  for (let k = 0; k < 8; k++) {
    const c = flip ? 7 - k : k;
    text(svg, M + k * S + S / 2, size - 6, files[c], { class: "ck-label", "text-anchor": "middle" });
    const r = flip ? 7 - k : k;
    text(svg, 11, M + k * S + S / 2 + 4, String(8 - r), { class: "ck-label", "text-anchor": "middle" });
  }
  const squares = view.squares || {};
  for (let n = 1; n <= 32; n++) {
    const id = String(n);
    const { r, c } = checkersCoords(n);
    const { x, y } = pos(r, c);
    centre[id] = { x: x + S / 2, y: y + S / 2 };
    const g = el("g", { class: "ck-square" }, svg);
    el("rect", { x, y, width: S, height: S, class: last.has(id) ? "ck-dark last" : "ck-dark" }, g);
    text(g, x + 4, y + 12, id, { class: "ck-num" });
    const piece = squares[id] || "";
    if (piece) {
      const colour = piece.toLowerCase() === "b" ? "black" : "white";
      const cx = x + S / 2;
      const cy = y + S / 2;
      const pr = S * 0.4;
      const pg = el("g", { class: `piece ${colour}${piece === piece.toUpperCase() ? " king" : ""}` }, g);
      el("circle", { cx: cx, cy: cy + 3, r: pr, class: "piece-shadow" }, pg);
      el("circle", { cx, cy, r: pr, class: `piece-body ${colour}` }, pg);
      el("circle", { cx, cy, r: pr * 0.72, class: `piece-ring ${colour}` }, pg);
      el("circle", { cx, cy, r: pr, fill: "url(#shine)", "pointer-events": "none" }, pg);
      if (piece === piece.toUpperCase()) crown(pg, cx, cy, pr * 0.9, `crown ${colour}`);
    }
    if (options.targets && options.targets.has(id)) {
      el("circle", { cx: x + S / 2, cy: y + S / 2, r: piece ? S * 0.46 : S * 0.15, class: piece ? "target-ring" : "target-dot" }, g);
    }
    clickable(g, id, options);
  }
  drawArrows(svg, (id) => centre[id] || null, options.arrows || [], 8);
  return svg;
}

// ---------------------------------------------------------------- backgammon

const BG = {
  F: 14, // frame
  TOP: 44, // above the top frame: names, pips, score
  W: 46, // point width
  R: 21, // checker radius
  H: 440, // playing field height
  BAR: 54,
  TRAY: 58,
  CUBE: 56, // the cube's column left of the board (gnubg's place): centred, or at its owner's side
};

function bgLayout() {
  const { F, TOP, W, H, BAR, TRAY, CUBE } = BG;
  const x0 = CUBE;
  const left = x0 + F;
  const leftEnd = left + 6 * W;
  const barX = leftEnd;
  const right = barX + BAR;
  const rightEnd = right + 6 * W;
  const trayX = rightEnd + F + 8;
  const top = TOP + F + 12;
  const bottom = top + H;
  const width = trayX + TRAY + F;
  const height = bottom + F + 12 + 30;
  return { x0, left, leftEnd, barX, right, rightEnd, trayX, top, bottom, width, height };
}

// Where point d (1..24, in the viewer's numbering) lies: x of its left edge and whether it is on top.
function bgPointPlace(d, L) {
  const { W } = BG;
  if (d <= 12) {
    const c = d - 1;
    const x = c < 6 ? L.rightEnd - (c + 1) * W : L.leftEnd - (c - 6 + 1) * W;
    return { x, topSide: false };
  }
  const c = d - 13;
  const x = c < 6 ? L.left + c * W : L.right + (c - 6) * W;
  return { x, topSide: true };
}

function drawChecker(g, cx, cy, player, cls = "") {
  const { R } = BG;
  const c = player === 0 ? "p0" : "p1";
  el("circle", { cx, cy: cy + 1.5, r: R, class: "checker-shadow" }, g);
  el("circle", { cx, cy, r: R, class: `checker ${c} ${cls}` }, g);
  el("circle", { cx, cy, r: R * 0.62, class: `checker-inner ${c}` }, g);
  el("circle", { cx, cy, r: R, fill: "url(#shine)", "pointer-events": "none" }, g);
}

const PIPS = {
  1: [[0.5, 0.5]],
  2: [[0.27, 0.27], [0.73, 0.73]],
  3: [[0.27, 0.27], [0.5, 0.5], [0.73, 0.73]],
  4: [[0.27, 0.27], [0.73, 0.27], [0.27, 0.73], [0.73, 0.73]],
  5: [[0.27, 0.27], [0.73, 0.27], [0.5, 0.5], [0.27, 0.73], [0.73, 0.73]],
  6: [[0.27, 0.25], [0.73, 0.25], [0.27, 0.5], [0.73, 0.5], [0.27, 0.75], [0.73, 0.75]],
};

export function drawDie(parent, x, y, size, value, player) {
  const g = el("g", { class: `die die-${player === 0 ? "p0" : "p1"}`, "data-value": value, "pointer-events": "none" }, parent);
  el("rect", { x, y, width: size, height: size, rx: size * 0.18, class: "die-face" }, g);
  for (const [px, py] of PIPS[value] || []) {
    el("circle", { cx: x + px * size, cy: y + py * size, r: size * 0.085, class: "die-pip" }, g);
  }
  const t = el("title", null, g);
  t.textContent = `die ${value}`;
  return g;
}

export function pipCounts(view) {
  const pts = view.points || [];
  let p0 = 25 * ((view.bar || [0, 0])[0] || 0);
  let p1 = 25 * ((view.bar || [0, 0])[1] || 0);
  pts.forEach((n, i) => {
    if (n > 0) p0 += n * (i + 1);
    else if (n < 0) p1 += -n * (24 - i);
  });
  return [p0, p1];
}

function renderBackgammon(container, view, options) {
  const L = bgLayout();
  const { F, W, R, H, BAR, TRAY } = BG;
  const viewer = options.viewer === 1 ? 1 : 0;
  const other = 1 - viewer;
  const svg = svgRoot(container, L.width, L.height, "backgammon", "backgammon board");
  const last = lastSquares(options.last);
  const anchors = {};
  const names = options.names || ["X", "O"];

  // header: the opponent (top) and the match; footer: the viewer (bottom)
  const pips = pipCounts(view);
  const match = view.match;
  const who = (p) => {
    const letter = p === 0 ? "X" : "O";
    const name = names[p] ? String(names[p]) : "";
    return !name || name === letter ? letter : name.startsWith(letter + " ") ? name : `${letter} · ${name}`;
  };
  const sideLine = (p, y) => {
    const g = el("g", { class: `side-line side-${p}` }, svg);
    drawCheckerIcon(g, L.left + 10, y - 5, p);
    let line = `${who(p)}   pips ${pips[p]}`;
    if (match) line += `   score ${(match.score || [0, 0])[p]}`;
    text(g, L.left + 26, y, line, { class: "side-text" });
    if (view.to_move === p) text(g, L.rightEnd, y, "to move", { class: "side-move", "text-anchor": "end" });
  };
  sideLine(other, 26);
  sideLine(viewer, L.height - 12);
  if (match) {
    let m = `match to ${match.length}`;
    if (match.crawford) m += " · Crawford";
    if (match.game !== undefined && match.game !== null) m += ` · game ${Number(match.game) + 1}`;
    text(svg, L.trayX + TRAY, 26, m, { class: "match-text", "text-anchor": "end" });
  }

  // frame, fields, bar, tray
  const fy = L.top - F;
  el("rect", { x: L.x0, y: fy, width: L.rightEnd + F - L.x0, height: H + 2 * F, rx: 10, class: "bg-frame" }, svg);
  el("rect", { x: L.left, y: L.top, width: 6 * W, height: H, class: "bg-field" }, svg);
  el("rect", { x: L.right, y: L.top, width: 6 * W, height: H, class: "bg-field" }, svg);
  el("rect", { x: L.barX, y: L.top - F, width: BAR, height: H + 2 * F, class: "bg-bar" }, svg);
  el("rect", { x: L.trayX - F / 2, y: fy, width: TRAY + F, height: H + 2 * F, rx: 10, class: "bg-frame" }, svg);
  const trayH = (H - 20) / 2;
  el("rect", { x: L.trayX, y: L.top, width: TRAY, height: trayH, class: "bg-tray" }, svg);
  el("rect", { x: L.trayX, y: L.bottom - trayH, width: TRAY, height: trayH, class: "bg-tray" }, svg);

  // points
  const pointLen = H / 2 - 30;
  const points = view.points || new Array(24).fill(0);
  for (let p = 1; p <= 24; p++) {
    const id = `p${p}`;
    const d = viewer === 0 ? p : 25 - p;
    const { x, topSide } = bgPointPlace(d, L);
    const g = el("g", { class: "bg-point" }, svg);
    const base = topSide ? L.top : L.bottom;
    const dir = topSide ? 1 : -1;
    el("rect", { x, y: topSide ? L.top : L.bottom - H / 2, width: W, height: H / 2, class: "hit" }, g);
    const tri = [
      [x + 1, base],
      [x + W - 1, base],
      [x + W / 2, base + dir * pointLen],
    ];
    const shade = d % 2 === 0 ? "pt-a" : "pt-b";
    el("polygon", { points: tri.map((q) => q.join(",")).join(" "), class: `point ${shade}${last.has(id) ? " last" : ""}` }, g);
    text(g, x + W / 2, topSide ? L.top - 3 : L.bottom + 11, d, { class: "pt-num", "text-anchor": "middle" });
    const n = points[p - 1] || 0;
    const owner = n > 0 ? 0 : 1;
    const count = Math.abs(n);
    const shown = Math.min(count, 5);
    const cx = x + W / 2;
    for (let k = 0; k < shown; k++) {
      const cy = base + dir * (R + 1 + k * 2 * R);
      drawChecker(g, cx, cy, owner);
    }
    if (count > 5) {
      const cy = base + dir * (R + 1 + 4 * 2 * R);
      text(g, cx, cy + 6, count, { class: `count ${owner === 0 ? "p0" : "p1"}`, "text-anchor": "middle" });
    }
    const topK = Math.max(0, Math.min(count, 5) - 1);
    anchors[id] = { x: cx, y: base + dir * (R + 1 + topK * 2 * R), base: { x: cx, y: base + dir * (R + 1) }, dir, count, owner };
    if (options.targets && options.targets.has(id)) {
      const k = Math.min(count, 4);
      el("circle", { cx, cy: base + dir * (R + 1 + k * 2 * R), r: R * 0.45, class: "target-dot" }, g);
    }
    clickable(g, id, options);
  }

  // the bar: the viewer's checkers in the top half (they enter in the top right), the other's below
  const bar = view.bar || [0, 0];
  const barCx = L.barX + BAR / 2;
  const mid = L.top + H / 2;
  for (const p of [viewer, other]) {
    const id = `bar${p}`;
    const upper = p === viewer;
    const g = el("g", { class: "bg-barhalf" }, svg);
    el("rect", { x: L.barX, y: upper ? L.top : mid, width: BAR, height: H / 2, class: "hit" }, g);
    const n = bar[p] || 0;
    const dir = upper ? -1 : 1;
    const start = mid + dir * (R + 36);
    for (let k = 0; k < Math.min(n, 4); k++) drawChecker(g, barCx, start + dir * k * 2 * R, p);
    if (n > 4) text(g, barCx, start + dir * 3 * 2 * R + 6, n, { class: `count ${p === 0 ? "p0" : "p1"}`, "text-anchor": "middle" });
    anchors[id] = { x: barCx, y: start };
    if (options.targets && options.targets.has(id)) el("circle", { cx: barCx, cy: start, r: R * 0.45, class: "target-dot" }, g);
    clickable(g, id, options);
  }

  // the trays: the viewer bears off into the bottom one
  const off = view.off || [0, 0];
  for (const p of [viewer, other]) {
    const id = `off${p}`;
    const bottomSide = p === viewer;
    const g = el("g", { class: "bg-off" }, svg);
    const y0 = bottomSide ? L.bottom - trayH : L.top;
    el("rect", { x: L.trayX, y: y0, width: TRAY, height: trayH, class: "hit" }, g);
    const n = off[p] || 0;
    const slab = 12;
    for (let k = 0; k < n; k++) {
      const y = bottomSide ? L.bottom - 4 - (k + 1) * slab : L.top + 4 + k * slab;
      el("rect", { x: L.trayX + 6, y: y + 1, width: TRAY - 12, height: slab - 2, rx: 3, class: `slab ${p === 0 ? "p0" : "p1"}` }, g);
    }
    if (n > 0) {
      const y = bottomSide ? L.bottom - trayH + 14 : L.top + trayH - 6;
      text(g, L.trayX + TRAY / 2, y, n, { class: "off-count", "text-anchor": "middle" });
    }
    anchors[id] = { x: L.trayX + TRAY / 2, y: bottomSide ? L.bottom - 40 : L.top + 40 };
    if (options.targets && options.targets.has(id)) el("circle", { cx: anchors[id].x, cy: anchors[id].y, r: R * 0.5, class: "target-dot" }, g);
    clickable(g, id, options);
  }

  // the cube: centre of the bar when nobody owns it, at its owner's edge, offered: in the field of the one asked
  const cube = view.cube;
  if (cube) {
    const size = 38;
    let cx = L.x0 / 2;
    let cy = mid;
    const value = cube.value || 1;
    if (cube.offered) {
      // offered: in the middle of the half of the side that must take or drop (the one not doubling)
      const decider = view.to_move === null || view.to_move === undefined ? other : view.to_move;
      cx = decider === viewer ? L.right + 3 * W : L.left + 3 * W;
    } else if (cube.owner === viewer) {
      cy = L.bottom - size / 2;
    } else if (cube.owner === other) {
      cy = L.top + size / 2;
    }
    const g = el("g", { class: `cube${cube.offered ? " offered" : ""}`, id: "cube", "pointer-events": "none", "data-value": value }, svg);
    el("rect", { x: cx - size / 2, y: cy - size / 2, width: size, height: size, rx: 6, class: "cube-face" }, g);
    text(g, cx, cy + 8, cube.owner === null || cube.owner === undefined ? (value === 1 ? 64 : value) : value, {
      class: "cube-value",
      "text-anchor": "middle",
    });
  }

  // the dice: on the right half for the viewer, the left half for the other (gnubg's places)
  const dice = view.dice;
  if (dice && dice.length) {
    const mover = view.to_move === null || view.to_move === undefined ? viewer : view.to_move;
    const size = 38;
    const cx = mover === viewer ? L.right + 3 * W : L.left + 3 * W;
    const used = options.usedDice || [];
    dice.forEach((v, i) => {
      const x = cx - size - 6 + i * (size + 12);
      const g = drawDie(svg, x, mid - size / 2, size, v, mover);
      if (used[i]) g.classList.add("used");
    });
  }

  drawArrows(
    svg,
    (id, from) => {
      const a = anchors[id];
      if (!a) return null;
      return a;
    },
    options.arrows || [],
    7,
  );
  return svg;
}

function drawCheckerIcon(g, cx, cy, player) {
  el("circle", { cx, cy, r: 8, class: `checker ${player === 0 ? "p0" : "p1"}` }, g);
}

// ---------------------------------------------------------------- partial moves, applied client-side

function applyStepBackgammon(view, from, to, mover) {
  const v = structuredClone(view);
  const sign = mover === 0 ? 1 : -1;
  v.points = v.points.slice();
  v.bar = (v.bar || [0, 0]).slice();
  v.off = (v.off || [0, 0]).slice();
  if (from && from.startsWith("bar")) v.bar[mover] = Math.max(0, v.bar[mover] - 1);
  else if (from && from.startsWith("p")) v.points[Number(from.slice(1)) - 1] -= sign;
  if (to && to.startsWith("off")) v.off[mover] += 1;
  else if (to && to.startsWith("p")) {
    const i = Number(to.slice(1)) - 1;
    if (v.points[i] * sign === -1) {
      v.points[i] = 0;
      v.bar[1 - mover] += 1;
    }
    v.points[i] += sign;
  }
  return v;
}

function applyStepCheckers(view, from, to) {
  const v = structuredClone(view);
  const sq = { ...(v.squares || {}) };
  const piece = sq[from] || "";
  sq[from] = "";
  const a = checkersCoords(from);
  const b = checkersCoords(to);
  if (Math.abs(a.r - b.r) === 2) {
    const over = checkersSquareAt((a.r + b.r) / 2, (a.c + b.c) / 2);
    if (over) sq[over] = "";
  }
  let p = piece;
  if (p === "b" && b.r === 7) p = "B";
  if (p === "w" && b.r === 0) p = "W";
  sq[to] = p;
  v.squares = sq;
  return v;
}

function applyStepTicTacToe(view, from, to, mover) {
  const v = structuredClone(view);
  const ids = v.ids || ["a3", "b3", "c3", "a2", "b2", "c2", "a1", "b1", "c1"];
  const i = ids.indexOf(to);
  v.cells = (v.cells || []).slice();
  if (i >= 0) v.cells[i] = mover === 0 ? "X" : "O";
  return v;
}

// The view after the steps (a partial move) are played by `mover`; the server's view itself is not touched.
export function applySteps(view, steps, mover) {
  let v = view;
  for (const [from, to] of steps) {
    if (view.kind === "backgammon") v = applyStepBackgammon(v, from, to, mover);
    else if (view.kind === "checkers") v = applyStepCheckers(v, from, to);
    else if (view.kind === "tictactoe") v = applyStepTicTacToe(v, from, to, mover);
  }
  return v;
}

// Whether square `id` holds a piece of `player` in the view (a source a step may start from).
export function holds(view, id, player) {
  if (id === null || id === undefined) return true;
  if (view.kind === "backgammon") {
    if (id.startsWith("bar")) return (view.bar || [0, 0])[Number(id.slice(3))] > 0;
    if (id.startsWith("p")) {
      const n = (view.points || [])[Number(id.slice(1)) - 1] || 0;
      return player === 0 ? n > 0 : n < 0;
    }
    return false;
  }
  if (view.kind === "checkers") {
    const piece = (view.squares || {})[id] || "";
    if (!piece) return false;
    return player === 0 ? piece.toLowerCase() === "b" : piece.toLowerCase() === "w";
  }
  return true;
}

const RENDERERS = { tictactoe: renderTicTacToe, checkers: renderCheckers, backgammon: renderBackgammon };

export function renderBoard(container, view, options = {}) {
  const render = view && RENDERERS[view.kind];
  if (!render) {
    container.replaceChildren();
    const p = document.createElement("p");
    p.className = "no-board";
    p.textContent = view ? `no renderer for board kind ${JSON.stringify(view.kind)}` : "no board";
    container.appendChild(p);
    return null;
  }
  return render(container, view, options);
}

export const KINDS = Object.keys(RENDERERS);
