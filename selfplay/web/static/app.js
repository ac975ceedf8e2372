// The page: Play / Watch / Arena / Replay, talking to the JSON API of docs/web.md.
// Every server string goes into the DOM with textContent (never innerHTML).

import { renderBoard, applySteps, holds } from "/static/boards.js";

const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------- helpers

function make(tag, props = {}, children = []) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (v === undefined || v === null) continue;
    if (k === "text") node.textContent = String(v);
    else if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, String(v));
  }
  for (const c of children) node.appendChild(typeof c === "string" ? document.createTextNode(c) : c);
  return node;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

class ApiError extends Error {
  constructor(message, status, data) {
    super(message);
    this.status = status;
    this.data = data;
  }
}

async function api(method, path, body) {
  const opts = { method, headers: { Accept: "application/json" } };
  if (method !== "GET") {
    opts.headers["Content-Type"] = "application/json";
    opts.body = typeof body === "string" ? body : JSON.stringify(body === undefined ? {} : body);
  }
  let response;
  try {
    response = await fetch(path, opts);
  } catch (e) {
    throw new ApiError(`the server cannot be reached (${e.message})`, 0, null);
  }
  const type = response.headers.get("content-type") || "";
  let data = null;
  if (type.includes("json")) {
    try {
      // seeds are 64-bit: keep the digits of one past 2**53 as a string, not a rounded number
      const raw = (await response.text()).replace(/("seed"\s*:\s*)(-?\d{16,})/g, '$1"$2"');
      data = JSON.parse(raw);
    } catch {
      data = null;
    }
  } else {
    data = await response.text();
  }
  if (!response.ok) {
    const msg = data && typeof data === "object" && data.error ? data.error : `${response.status} ${response.statusText}`;
    throw new ApiError(String(msg), response.status, data);
  }
  return data;
}

function showError(err) {
  const msg = err instanceof Error ? err.message : String(err);
  $("error-text").textContent = msg;
  $("error").hidden = false;
}

function clearError() {
  $("error").hidden = true;
  $("error-text").textContent = "";
}

function fillSelect(select, options, keep = true) {
  const old = select.value;
  select.replaceChildren();
  for (const o of options) select.appendChild(make("option", { value: o.value, text: o.label }));
  if (keep && options.some((o) => o.value === old)) select.value = old;
}

function gameName(spec) {
  return String(spec || "").split(",")[0].trim();
}

const SIDE_NAMES = { tictactoe: ["X", "O"], checkers: ["Black", "White"], backgammon: ["X", "O"] };

function sideName(kind, p) {
  if (p === null || p === undefined) return "dice";
  return (SIDE_NAMES[kind] || ["first", "second"])[p] || `player ${p}`;
}

function seatLabel(session, p) {
  const side = sideName(session.kind, p);
  const seat = (session.seats || [])[p];
  if (!seat) return side;
  const name = seat.name ? String(seat.name) : "";
  if (name.startsWith(side + " ") || name === side) return name; // the server's names read "X (you)", "O (td:builtin)"
  const who = seat.human ? "you" : name || seat.agent || "agent";
  return who && who !== side ? `${side} (${who})` : side;
}

function seatNames(session) {
  return (session.seats || []).map((s, p) => s.name || (s.human ? "you" : s.agent) || sideName(session.kind, p));
}

// ---------------------------------------------------------------- state

const state = {
  meta: null,
  tab: "play",
  play: { session: null, chosen: [], selected: null, hint: null, token: 0, busy: false },
  watch: { session: null, playing: false, token: 0, busy: false },
  arena: { game: "", page: 1, perPage: 20, total: 0, loaded: false },
  replay: { id: null, game: null, index: 0, analysis: null, job: null, polling: 0 },
  analyses: new Map(), // game id -> analysis (kept while the page lives)
};

// ---------------------------------------------------------------- meta and the forms

function agentsFor(spec) {
  const agents = (state.meta && state.meta.agents) || {};
  return agents[spec] || agents[gameName(spec)] || [];
}

function agentOptions(spec, extra = []) {
  const opts = extra.slice();
  for (const a of agentsFor(spec)) {
    opts.push({ value: a.spec, label: a.strength ? `${a.spec} — ${a.strength}` : a.spec });
  }
  return opts;
}

function currentGameSpec(prefix) {
  const typed = $(`${prefix}-game`).value.trim();
  return typed || $(`${prefix}-game-select`).value;
}

function refreshAgentSelects(prefix) {
  const spec = currentGameSpec(prefix);
  if (prefix === "play") {
    const opp = $("play-opponent-select");
    fillSelect(opp, agentOptions(spec, []).concat([{ value: "human", label: "human — two players at this board" }]), false);
    $("play-opponent").value = opp.value || "";
    fillSelect($("play-hint-select"), agentOptions(spec, [{ value: "", label: "default hint agent" }]), false);
    $("play-hint").value = "";
  } else {
    const opts = agentOptions(spec, []);
    const a = $("watch-agent-a-select");
    const b = $("watch-agent-b-select");
    fillSelect(a, opts, false);
    fillSelect(b, opts, false);
    if (opts.length > 1) b.value = opts[1].value;
    $("watch-agent-a").value = a.value || "";
    $("watch-agent-b").value = b.value || "";
  }
}

function setupForms() {
  const games = (state.meta.games || []).map((g) => ({ value: g.spec, label: g.label && g.label !== g.spec ? `${g.label} (${g.spec})` : g.spec }));
  for (const prefix of ["play", "watch"]) {
    const sel = $(`${prefix}-game-select`);
    fillSelect(sel, games, false);
    $(`${prefix}-game`).value = sel.value || "";
    sel.addEventListener("change", () => {
      $(`${prefix}-game`).value = sel.value;
      refreshAgentSelects(prefix);
    });
    $(`${prefix}-game`).addEventListener("input", () => syncSelect(sel, $(`${prefix}-game`).value.trim()));
    $(`${prefix}-game`).addEventListener("change", () => {
      syncSelect(sel, $(`${prefix}-game`).value.trim());
      refreshAgentSelects(prefix);
    });
    refreshAgentSelects(prefix);
  }
  const link = (selId, inputId) => {
    $(selId).addEventListener("change", () => ($(inputId).value = $(selId).value));
    $(inputId).addEventListener("input", () => syncSelect($(selId), $(inputId).value.trim()));
  };
  link("play-opponent-select", "play-opponent");
  link("play-hint-select", "play-hint");
  link("watch-agent-a-select", "watch-agent-a");
  link("watch-agent-b-select", "watch-agent-b");
  if (state.meta.db) $("db-name").textContent = `database: ${state.meta.db}`;
}

// The select shows the typed spec when it is one of its options, else nothing (the text field wins).
function syncSelect(select, typed) {
  const i = Array.from(select.options).findIndex((o) => o.value === typed);
  select.selectedIndex = i;
}

function seedOf(id) {
  const text = $(id).value.trim();
  if (text === "") return null;
  const n = Number(text);
  if (/^-?\d+$/.test(text) && !Number.isSafeInteger(n)) return { digits: text }; // sent as digits, see jsonBody
  return Number.isInteger(n) ? n : text; // a bad seed goes to the server, which says why
}

// JSON text of a request body whose seed may be a {digits} placeholder (a whole number past 2**53).
function jsonBody(body) {
  const seed = body.seed;
  if (seed && typeof seed === "object" && seed.digits) {
    return JSON.stringify({ ...body, seed: "@@SEED@@" }).replace('"@@SEED@@"', seed.digits);
  }
  return JSON.stringify(body);
}

// ---------------------------------------------------------------- move input (Play)

function matchesAsSet(kind) {
  // backgammon: the dice may be played in any order; elsewhere the steps come in the turn's own order
  return kind === "backgammon";
}

// A turn's [from, to] steps, the actions without squares (a roll, a cube action) left out.
function stepsOf(turn) {
  return ((turn && turn.steps) || []).filter((x) => Array.isArray(x));
}

// Steps as a list of [from, to]: a replay move carries one step (or null), a turn a list of them.
function normSteps(x) {
  if (!Array.isArray(x) || !x.length) return [];
  if (x.some((e) => Array.isArray(e))) return x.filter((e) => Array.isArray(e));
  return x.length === 2 ? [x] : [];
}

function sameStep(a, b) {
  const norm = (x) => (x === null || x === undefined ? null : String(x));
  return norm(a[0]) === norm(b[0]) && norm(a[1]) === norm(b[1]);
}

// The indices of turn.steps the chosen steps use, or null when the turn does not fit them.
function usedBy(turn, chosen, asSet) {
  const steps = stepsOf(turn);
  if (chosen.length > steps.length) return null;
  if (!asSet) {
    for (let i = 0; i < chosen.length; i++) if (!sameStep(steps[i], chosen[i])) return null;
    return chosen.map((_, i) => i);
  }
  const used = [];
  for (const c of chosen) {
    const j = steps.findIndex((s, k) => !used.includes(k) && sameStep(s, c));
    if (j < 0) return null;
    used.push(j);
  }
  return used;
}

function nextSteps(turn, used, asSet) {
  const steps = stepsOf(turn);
  if (!asSet) return used.length < steps.length ? [{ step: steps[used.length], index: used.length }] : [];
  return steps.map((step, index) => ({ step, index })).filter((x) => !used.includes(x.index));
}

// What a click may do now: sources to pick, cells to drop on (steps from null), and the fitting turns.
function inputOptions() {
  const p = state.play;
  const s = p.session;
  const empty = { selectable: new Set(), drops: new Map(), targets: new Map(), fitting: [] };
  if (!s || s.phase !== "human" || !s.turns || !s.turns.length || p.busy) return empty;
  const asSet = matchesAsSet(s.kind);
  const mover = s.to_move;
  const view = applySteps(s.board, p.chosen, mover);
  const out = { selectable: new Set(), drops: new Map(), targets: new Map(), fitting: [] };
  for (const turn of s.turns) {
    const used = usedBy(turn, p.chosen, asSet);
    if (!used) continue;
    out.fitting.push({ turn, used });
    for (const { step } of nextSteps(turn, used, asSet)) {
      if (step[0] === null || step[0] === undefined) {
        const to = String(step[1]);
        if (!out.drops.has(to)) out.drops.set(to, [[null, to]]);
      } else if (holds(view, String(step[0]), mover)) {
        out.selectable.add(String(step[0]));
      }
    }
  }
  if (p.selected !== null && out.selectable.has(p.selected)) {
    // destinations: one next step, or a chain of next steps moving the same piece (13/7/2, a multi-jump)
    for (const { turn, used } of out.fitting) {
      const walk = (pos, usedNow, path) => {
        if (path.length > 8) return;
        for (const { step, index } of nextSteps(turn, usedNow, asSet)) {
          if (step[0] === null || String(step[0]) !== pos) continue;
          const to = String(step[1]);
          const chain = path.concat([[String(step[0]), to]]);
          const known = out.targets.get(to);
          if (!known || known.length > chain.length) out.targets.set(to, chain);
          if (!to.startsWith("off")) walk(to, usedNow.concat([index]), chain);
        }
      };
      walk(p.selected, used, []);
    }
  }
  return out;
}

function resetMove() {
  state.play.chosen = [];
  state.play.selected = null;
  drawGame();
}

async function addSteps(steps) {
  const p = state.play;
  const s = p.session;
  p.chosen = p.chosen.concat(steps);
  p.selected = null;
  const asSet = matchesAsSet(s.kind);
  const fitting = s.turns.map((turn) => ({ turn, used: usedBy(turn, p.chosen, asSet) })).filter((x) => x.used);
  if (!fitting.length) {
    p.chosen = [];
    drawGame();
    return;
  }
  const complete = fitting.filter((x) => stepsOf(x.turn).length === p.chosen.length);
  const longer = fitting.filter((x) => stepsOf(x.turn).length > p.chosen.length);
  if (complete.length && !longer.length) {
    await submitTurn(complete[0].turn);
    return;
  }
  if (!asSet) {
    // a multi-jump half done: the piece that jumped is the only one that may go on, so it stays picked
    const opts = inputOptions();
    const last = String(p.chosen[p.chosen.length - 1][1]);
    if (opts.selectable.size === 1 && opts.selectable.has(last)) p.selected = last;
  }
  drawGame();
}

async function submitTurn(turn) {
  await playRequest("move", { actions: turn.actions });
}

function onSquare(id) {
  const p = state.play;
  if (!p.session || p.busy) return;
  const opts = inputOptions();
  if (p.selected !== null && opts.targets.has(id)) {
    addSteps(opts.targets.get(id));
    return;
  }
  if (opts.drops.has(id)) {
    addSteps(opts.drops.get(id));
    return;
  }
  if (opts.selectable.has(id)) {
    p.selected = id; // a second click on the picked piece keeps it picked (a multi-jump clicked step by step)
  } else {
    p.selected = null;
  }
  drawGame();
}

// ---------------------------------------------------------------- the game panel (Play and Watch)

function activeGame() {
  return state.tab === "watch" ? state.watch : state.play;
}

function diceUsed(session, chosen) {
  const dice = (session.board && session.board.dice) || null;
  if (!dice || session.kind !== "backgammon" || !chosen.length) return [];
  const mover = session.to_move;
  const own = (id) => {
    if (id.startsWith("bar")) return 25;
    if (id.startsWith("off")) return 0;
    const p = Number(id.slice(1));
    return mover === 0 ? p : 25 - p;
  };
  const doubles = dice.length === 2 && dice[0] === dice[1];
  if (doubles) {
    const n = chosen.length;
    return [n >= 2, n >= 4];
  }
  const used = dice.map(() => false);
  for (const [from, to] of chosen) {
    const d = own(String(from)) - own(String(to));
    let i = dice.findIndex((v, k) => !used[k] && v === d);
    if (i < 0) i = dice.findIndex((v, k) => !used[k] && v > d);
    if (i >= 0) used[i] = true;
  }
  return used;
}

function statusText(session, isWatch) {
  if (!session) return isWatch ? "Choose two agents and press Start." : "Choose a game and press New game.";
  if (session.phase === "over" || session.result) return session.result || "the game is over";
  const mover = session.to_move;
  const who = mover === null || mover === undefined ? "" : seatLabel(session, mover);
  const dice = session.board && session.board.dice;
  const diceText = dice && dice.length ? ` — rolled ${dice.join("-")}` : "";
  if (session.phase === "agent") {
    if (isWatch) return `${who} to move${diceText}`;
    return `${who} is thinking…`;
  }
  if (session.cube_actions && session.cube_actions.length && !(session.turns && session.turns.length)) {
    const names = session.cube_actions.map((c) => c.text).join(" / ");
    return `Your decision, ${who}: ${names}`;
  }
  return `Your move, ${who}${diceText}`;
}

const CUBE_IDS = ["beaver", "double", "take", "drop", "roll"];

function cubeButtonId(text, taken) {
  const t = String(text).toLowerCase();
  let word = CUBE_IDS.find((w) => t.includes(w));
  if (!word && (t.includes("pass") || t.includes("reject"))) word = "drop";
  if (!word && t.includes("accept")) word = "take";
  if (!word || taken.has(word)) return null;
  taken.add(word);
  return `btn-${word}`;
}

function drawGame() {
  const isWatch = state.tab === "watch";
  const g = activeGame();
  const s = g.session;
  const boardBox = $("board");
  // for browser tests: what the page is doing (data-phase: the session's phase; data-busy: a request in flight)
  boardBox.dataset.phase = s ? s.phase : "";
  boardBox.dataset.busy = g.busy ? "true" : "false";
  $("status").textContent = statusText(s, isWatch);
  $("status").classList.toggle("thinking", !!s && s.phase === "agent" && !isWatch);
  $("status").classList.toggle("over", !!s && (s.phase === "over" || !!s.result));
  if (!s) {
    boardBox.replaceChildren(make("div", { class: "placeholder", text: isWatch ? "No match yet." : "No game yet." }));
    $("log").replaceChildren();
    $("partial").hidden = true;
    updateControls(null, isWatch);
    return;
  }
  const arrows = [];
  const lastSteps = s.last ? normSteps(s.last.steps) : [];
  if (lastSteps.length) arrows.push({ steps: lastSteps, cls: "last-arrow" });
  let view = s.board;
  let opts = {
    viewer: s.viewer,
    names: seatNames(s),
    last: lastSteps,
    arrows,
  };
  if (!isWatch) {
    const p = state.play;
    if (p.hint && p.hint.best && !p.chosen.length) {
      arrows.push({ steps: normSteps(p.hint.best.steps), cls: "hint-arrow", id: "hint-arrow" });
    }
    if (p.chosen.length || p.selected !== null) arrows.splice(0, arrows.length); // the move being made, not the last one
    const input = inputOptions();
    view = applySteps(s.board, p.chosen, s.to_move);
    const clickableTargets = new Set(input.targets.keys());
    for (const d of input.drops.keys()) clickableTargets.add(d);
    opts = {
      ...opts,
      selectable: input.selectable,
      selected: p.selected,
      targets: clickableTargets,
      onSquare,
      usedDice: diceUsed(s, p.chosen),
    };
    if (p.chosen.length) opts.last = p.chosen;
    const partial = $("partial");
    partial.hidden = !p.chosen.length;
    $("partial-text").textContent = p.chosen.length ? `your move so far: ${partialText(s.kind, p.chosen)}` : "";
    const fitting = input.fitting;
    const complete = fitting.filter((x) => stepsOf(x.turn).length === p.chosen.length);
    const submit = $("btn-submit-move");
    submit.hidden = !(p.chosen.length && complete.length);
    submit.onclick = complete.length ? () => submitTurn(complete[0].turn) : null;
  } else {
    $("partial").hidden = true;
  }
  const svg = renderBoard(boardBox, view, opts);
  if (svg) svg.classList.toggle("interactive", !isWatch && s.phase === "human");
  drawLog(s);
  updateControls(s, isWatch);
}

function partialText(kind, steps) {
  if (kind === "checkers") {
    const jump = steps.some(([a, b]) => Math.abs(Number(a) - Number(b)) > 5);
    return [steps[0][0], ...steps.map((x) => x[1])].join(jump ? "x" : "-");
  }
  return steps.map(([a, b]) => (a ? `${stripP(a)}/${stripP(b)}` : stripP(b))).join(" ");
}

function stripP(id) {
  const t = String(id);
  if (/^p\d+$/.test(t)) return t.slice(1);
  if (t.startsWith("bar")) return "bar";
  if (t.startsWith("off")) return "off";
  return t;
}

function drawLog(s) {
  const log = $("log");
  log.replaceChildren();
  for (const line of s.log || []) log.appendChild(make("li", { text: line }));
  log.scrollTop = log.scrollHeight;
}

function updateControls(s, isWatch) {
  $("play-form").hidden = isWatch;
  $("watch-form").hidden = !isWatch;
  $("play-controls").hidden = isWatch;
  $("watch-controls").hidden = !isWatch;
  $("hint-panel").hidden = isWatch || !state.play.hint;
  if (isWatch) {
    const over = !s || s.phase === "over" || !!s.result;
    $("btn-watch-step").disabled = over || state.watch.busy;
    $("btn-watch-pause").disabled = over;
    $("btn-watch-pause").textContent = state.watch.playing ? "Pause" : "▶ Play";
    $("btn-watch-pause").dataset.playing = state.watch.playing ? "true" : "false";
    $("resign-panel").hidden = true;
    $("save-panel").hidden = true;
    return;
  }
  const p = state.play;
  const live = !!s && s.phase !== "over" && !s.result;
  const human = !!s && s.phase === "human";
  $("btn-undo").disabled = !s || !s.can_undo || p.busy;
  $("btn-hint").disabled = !human || p.busy;
  $("btn-resign").disabled = !live || p.busy;
  $("btn-save").disabled = !s;
  const link = $("record-link");
  if (s) {
    link.href = `/api/sessions/${encodeURIComponent(s.id)}/record`;
    link.setAttribute("download", ""); // the server's Content-Disposition names the file
    link.classList.remove("disabled");
  } else {
    link.href = "#";
    link.classList.add("disabled");
  }
  const cube = $("cube-buttons");
  cube.replaceChildren();
  const taken = new Set();
  for (const c of (human && s.cube_actions) || []) {
    const id = cubeButtonId(c.text, taken);
    const b = make("button", { type: "button", class: "cube-button", text: c.text, "data-action": c.action });
    if (id) b.id = id;
    b.disabled = p.busy;
    b.addEventListener("click", () => playRequest("move", { actions: [c.action] }));
    cube.appendChild(b);
  }
  const turns = (human && s.turns) || [];
  const pick = $("turn-select");
  pick.replaceChildren();
  turns.forEach((t, i) => pick.appendChild(make("option", { value: i, text: t.text || `move ${i + 1}` })));
  $("btn-play-turn").disabled = !turns.length || p.busy;
  pick.disabled = !turns.length;
  pick.parentElement.hidden = !turns.length;
}

// ---------------------------------------------------------------- Play requests

async function playRequest(what, body) {
  const p = state.play;
  const s = p.session;
  if (!s || p.busy) return;
  p.busy = true;
  if (state.tab === "play") drawGame();
  try {
    const next = await api("POST", `/api/sessions/${encodeURIComponent(s.id)}/${what}`, body);
    clearError();
    p.busy = false;
    takePlaySession(next);
  } catch (e) {
    p.busy = false;
    p.chosen = [];
    p.selected = null;
    showError(e);
    drawGame();
  }
}

function takePlaySession(session) {
  const p = state.play;
  const changed = !p.session || p.session.id !== session.id;
  p.session = session;
  p.chosen = [];
  p.selected = null;
  p.hint = null;
  $("hint-panel").hidden = true;
  if (changed) {
    $("resign-panel").hidden = true;
    $("save-panel").hidden = true;
  }
  try {
    sessionStorage.setItem("selfplay.play", session.id);
  } catch {
    /* storage may be off */
  }
  if (state.tab === "play") drawGame();
  runAgents();
}

async function runAgents() {
  const p = state.play;
  const token = ++p.token;
  let first = true;
  while (p.session && p.session.phase === "agent" && token === p.token) {
    if (!first) await sleep(200);
    first = false;
    if (token !== p.token) return;
    p.busy = true;
    if (state.tab === "play") drawGame();
    try {
      const next = await api("POST", `/api/sessions/${encodeURIComponent(p.session.id)}/advance`);
      if (token !== p.token) return;
      p.session = next;
    } catch (e) {
      p.busy = false;
      if (token === p.token) {
        showError(e);
        if (state.tab === "play") drawGame();
      }
      return;
    }
    p.busy = false;
    if (state.tab === "play") drawGame();
  }
}

async function newGame(ev) {
  ev.preventDefault();
  const game = currentGameSpec("play");
  const opponent = $("play-opponent").value.trim() || $("play-opponent-select").value;
  const hint = $("play-hint").value.trim() || $("play-hint-select").value || null;
  const start = $("play-start").value.trim() || null;
  const body = { game, opponent, you: $("play-you").value, seed: seedOf("play-seed"), hint_agent: hint, start };
  const btn = $("btn-new");
  btn.disabled = true;
  state.play.token++; // stops a running agent loop of the old game
  try {
    const s = await api("POST", "/api/sessions", jsonBody(body));
    clearError();
    state.play.busy = false;
    takePlaySession(s);
  } catch (e) {
    showError(e);
  } finally {
    btn.disabled = false;
  }
}

async function hint() {
  const p = state.play;
  if (!p.session || p.busy) return;
  p.busy = true;
  $("btn-hint").disabled = true;
  try {
    const h = await api("POST", `/api/sessions/${encodeURIComponent(p.session.id)}/hint`);
    clearError();
    p.hint = h;
    const list = $("hint-lines");
    list.replaceChildren();
    for (const line of h.lines || []) list.appendChild(make("li", { text: line }));
    if (!(h.lines || []).length) list.appendChild(make("li", { text: "no hint" }));
  } catch (e) {
    showError(e);
  } finally {
    p.busy = false;
    drawGame();
  }
}

function openResign() {
  const s = state.play.session;
  if (!s) return;
  $("save-panel").hidden = true;
  const box = $("resign-options");
  box.replaceChildren();
  const options = s.resign_options && s.resign_options.length ? s.resign_options : [{ kind: "single", points: null }];
  options.forEach((o, i) => {
    const id = `resign-${o.kind}`;
    const input = make("input", { type: "radio", name: "resign-kind", id, value: o.kind, class: "resign-option", "data-kind": o.kind });
    if (i === 0) input.checked = true;
    const pts = o.points === null || o.points === undefined ? "" : ` — ${o.points} point${o.points === 1 ? "" : "s"}`;
    let label = `${o.kind}${pts}`;
    if (o.text) label = /point/.test(o.text) || !pts ? `${o.kind}: ${o.text}` : `${o.kind}${pts}: ${o.text}`;
    box.appendChild(make("label", { for: id, class: "option" }, [input, ` ${label}`]));
  });
  $("resign-panel").hidden = false;
}

async function confirmResign() {
  const checked = document.querySelector('input[name="resign-kind"]:checked');
  const kind = checked ? checked.value : "single";
  $("resign-panel").hidden = true;
  await playRequest("resign", { kind });
}

function openSave() {
  const s = state.play.session;
  if (!s) return;
  $("resign-panel").hidden = true;
  const name = $("save-name");
  // the game declares its record's format: record_name is "checkers.pdn", "backgammon.txt", ...
  const ext = (s.record_name || "game.txt").split(".").pop();
  if (!name.value) name.value = `${gameName(s.game) || "game"}-${s.id}.${ext}`;
  $("save-message").textContent = "";
  $("btn-save-replace").hidden = true;
  $("save-panel").hidden = false;
  name.focus();
}

async function save(replace) {
  const s = state.play.session;
  if (!s) return;
  const name = $("save-name").value.trim();
  const msg = $("save-message");
  const body = replace ? { name, replace: true } : { name };
  try {
    const r = await api("POST", `/api/sessions/${encodeURIComponent(s.id)}/save`, body);
    clearError();
    msg.textContent = `saved as ${r.saved}`;
    msg.className = "message ok";
    $("btn-save-replace").hidden = true;
  } catch (e) {
    msg.textContent = e.message;
    msg.className = "message bad";
    if (e.status === 409) $("btn-save-replace").hidden = false;
    else showError(e);
  }
}

// ---------------------------------------------------------------- Watch

async function watchStart(ev) {
  ev.preventDefault();
  const w = state.watch;
  w.token++;
  w.playing = false;
  const game = currentGameSpec("watch");
  const a = $("watch-agent-a").value.trim() || $("watch-agent-a-select").value;
  const b = $("watch-agent-b").value.trim() || $("watch-agent-b-select").value;
  try {
    const s = await api("POST", "/api/sessions", jsonBody({ game, watch: [a, b], seed: seedOf("watch-seed") }));
    clearError();
    w.session = s;
    w.busy = false;
    try {
      sessionStorage.setItem("selfplay.watch", s.id);
    } catch {
      /* storage may be off */
    }
    w.playing = true;
    if (state.tab === "watch") drawGame();
    watchLoop();
  } catch (e) {
    showError(e);
  }
}

function watchDelay() {
  const v = Number($("watch-speed").value);
  return Number.isFinite(v) && v >= 0 ? Math.min(v, 60) * 1000 : 1000;
}

function watchOver() {
  const s = state.watch.session;
  return !s || s.phase === "over" || !!s.result;
}

async function watchStep() {
  const w = state.watch;
  if (watchOver() || w.busy) return false;
  w.busy = true;
  try {
    w.session = await api("POST", `/api/sessions/${encodeURIComponent(w.session.id)}/advance`);
    clearError();
    return true;
  } catch (e) {
    showError(e);
    w.playing = false;
    return false;
  } finally {
    w.busy = false;
    if (state.tab === "watch") drawGame();
  }
}

async function watchLoop() {
  const w = state.watch;
  const token = ++w.token;
  while (w.playing && token === w.token && !watchOver()) {
    const ok = await watchStep();
    if (!ok || token !== w.token) break;
    const until = Date.now() + watchDelay();
    while (Date.now() < until && w.playing && token === w.token) await sleep(Math.min(100, until - Date.now()));
  }
  if (token === w.token) {
    w.playing = false;
    if (state.tab === "watch") drawGame();
  }
}

function watchToggle() {
  const w = state.watch;
  if (watchOver()) return;
  w.playing = !w.playing;
  if (w.playing) watchLoop();
  else w.token++;
  drawGame();
}

async function watchStepButton() {
  const w = state.watch;
  if (w.playing) {
    w.playing = false;
    w.token++;
  }
  await watchStep();
}

// ---------------------------------------------------------------- Arena

function qs(params) {
  const u = new URLSearchParams();
  for (const [k, v] of Object.entries(params)) if (v !== null && v !== undefined && v !== "") u.set(k, String(v));
  const s = u.toString();
  return s ? `?${s}` : "";
}

function fmt(x, digits = 0) {
  if (x === null || x === undefined || x === "") return "";
  const n = Number(x);
  return Number.isFinite(n) ? n.toFixed(digits) : String(x);
}

async function loadArena() {
  const a = state.arena;
  const box = $("ratings");
  if (state.meta && !state.meta.db) {
    box.replaceChildren(make("p", { class: "muted", text: "No database: start the server with --db arena.sqlite to browse ratings and stored games." }));
    $("rating-plot").hidden = true;
    $("pairs").replaceChildren();
    $("games-body").replaceChildren();
    $("page-info").textContent = "";
    return;
  }
  let r;
  try {
    r = await api("GET", `/api/arena/ratings${qs({ game: a.game })}`);
  } catch (e) {
    showError(e);
    return;
  }
  const games = r.games || [];
  const sel = $("arena-game");
  fillSelect(sel, games.map((g) => ({ value: g, label: g })));
  if (!a.game && games.length) {
    a.game = sel.value || games[0];
    if (r.groups && games.length > 1) {
      // the answer may have been for another default game: ask again for the one shown
      try {
        r = await api("GET", `/api/arena/ratings${qs({ game: a.game })}`);
      } catch (e) {
        showError(e);
        return;
      }
    }
  }
  sel.value = a.game;
  a.loaded = true;
  const warn = $("ratings-warning");
  warn.textContent = r.warning || "";
  warn.hidden = !r.warning;
  box.replaceChildren();
  const groups = r.groups || [];
  if (!groups.length) box.appendChild(make("p", { class: "muted", text: "No rated games for this game yet." }));
  groups.forEach((g, i) => {
    const caption = groups.length > 1 ? `Group ${i + 1}${g.anchor ? ` (anchor ${g.anchor})` : ""}` : g.anchor ? `Anchor ${g.anchor}` : "Ratings";
    const table = make("table", { class: "table ratings-table" });
    table.appendChild(make("caption", { text: caption }));
    const head = make("tr", {}, ["#", "agent", "Elo", "± 95 %", "W", "D", "L", "games"].map((h, k) => make("th", { text: h, class: k >= 2 ? "num" : "" })));
    table.appendChild(make("thead", {}, [head]));
    const body = make("tbody");
    (g.rows || []).forEach((row, k) => {
      body.appendChild(
        make("tr", { class: "rating-row", "data-agent": row.agent }, [
          make("td", { text: k + 1 }),
          make("td", { class: "agent", text: row.agent }),
          make("td", { class: "num", text: fmt(row.elo) }),
          make("td", { class: "num", text: row.ci === null || row.ci === undefined ? "" : `± ${fmt(row.ci)}` }),
          make("td", { class: "num", text: row.w }),
          make("td", { class: "num", text: row.d }),
          make("td", { class: "num", text: row.l }),
          make("td", { class: "num", text: row.games }),
        ]),
      );
    });
    table.appendChild(body);
    box.appendChild(table);
  });
  showPairs(r.pairs || []);
  const img = $("rating-plot");
  img.hidden = true;
  $("rating-plot-caption").textContent = "";
  if (a.game) {
    img.onload = () => {
      img.hidden = false;
    };
    img.onerror = () => {
      img.hidden = true;
      $("rating-plot-caption").textContent = "no rating plot for this game";
    };
    img.src = `/api/arena/plot.png${qs({ game: a.game, t: Date.now() })}`;
  }
  await loadGames();
}

// Each pair's head to head (`selfplay ratings --pairs`), from the first agent's side; ppg only where the game has
// points (backgammon's gammons and cube), else the column is left out.
function showPairs(pairs) {
  const box = $("pairs");
  box.replaceChildren();
  if (!pairs.length) return;
  const points = pairs.some((p) => p.ppg !== null && p.ppg !== undefined);
  const table = make("table", { class: "table pairs-table", id: "pairs-table" });
  table.appendChild(make("caption", { text: "Head to head (from the first agent's side)" }));
  const heads = ["agent", "vs", "games", "W", "D", "L", "score %"].concat(points ? ["ppg ± s.e."] : []);
  table.appendChild(make("thead", {}, [make("tr", {}, heads.map((h, k) => make("th", { text: h, class: k >= 2 ? "num" : "" })))]));
  const body = make("tbody");
  for (const p of pairs) {
    const cells = [
      make("td", { class: "agent", text: p.a }),
      make("td", { class: "agent", text: p.b }),
      make("td", { class: "num", text: p.games }),
      make("td", { class: "num", text: p.w }),
      make("td", { class: "num", text: p.d }),
      make("td", { class: "num", text: p.l }),
      make("td", { class: "num", text: fmt(100 * p.score, 1) }),
    ];
    if (points) {
      const ppg = p.ppg === null || p.ppg === undefined ? "" : `${p.ppg >= 0 ? "+" : ""}${fmt(p.ppg, 3)}`;
      cells.push(make("td", { class: "num", text: ppg + (p.ppg_se === null || p.ppg_se === undefined ? "" : ` ± ${fmt(p.ppg_se, 3)}`) }));
    }
    body.appendChild(make("tr", { class: "pair-row", "data-agents": `${p.a} ${p.b}` }, cells));
  }
  table.appendChild(body);
  box.appendChild(table);
}

async function loadGames() {
  const a = state.arena;
  const params = {
    game: a.game,
    agent: $("filter-agent").value.trim(),
    result: $("filter-result").value,
    min_plies: $("filter-min-plies").value.trim(),
    max_plies: $("filter-max-plies").value.trim(),
    page: a.page,
    per_page: a.perPage,
  };
  let r;
  try {
    r = await api("GET", `/api/arena/games${qs(params)}`);
  } catch (e) {
    showError(e);
    return;
  }
  clearError();
  a.total = r.total || 0;
  if (r.page) a.page = r.page;
  if (r.per_page) a.perPage = r.per_page;
  const body = $("games-body");
  body.replaceChildren();
  for (const g of r.games || []) {
    const agents = Array.isArray(g.agents) ? g.agents.join(" vs ") : g.agents;
    const tr = make("tr", { class: "game-row", "data-game-id": g.id, tabindex: 0, title: "replay this game" }, [
      make("td", { class: "num", text: g.id }),
      make("td", { text: agents }),
      make("td", { text: g.result }),
      make("td", { class: "num", text: g.plies }),
      make("td", { class: "num", text: g.seed }),
    ]);
    const open = () => (location.hash = `#replay/${encodeURIComponent(g.id)}`);
    tr.addEventListener("click", open);
    tr.addEventListener("keydown", (ev) => {
      if (ev.key === "Enter") open();
    });
    body.appendChild(tr);
  }
  if (!(r.games || []).length) body.appendChild(make("tr", {}, [make("td", { colspan: 5, class: "muted", text: "no stored games match" })]));
  const pages = Math.max(1, Math.ceil(a.total / a.perPage));
  $("page-info").textContent = `page ${a.page} of ${pages} · ${a.total} game${a.total === 1 ? "" : "s"}`;
  $("btn-page-prev").disabled = a.page <= 1;
  $("btn-page-next").disabled = a.page >= pages;
}

// ---------------------------------------------------------------- Replay

async function openReplay(id) {
  const r = state.replay;
  if (r.id === id && r.game) {
    drawReplay();
    return;
  }
  r.id = id;
  r.game = null;
  r.index = 0;
  r.analysis = state.analyses.get(id) || null;
  r.polling++;
  $("progress").hidden = true;
  $("progress-text").textContent = "";
  $("replay-board").replaceChildren(make("div", { class: "placeholder", text: "loading…" }));
  $("replay-moves").replaceChildren();
  $("value-curve-box").replaceChildren();
  $("analysis-summary").replaceChildren();
  $("analysis-info").textContent = "";
  try {
    const g = await api("GET", `/api/arena/games/${encodeURIComponent(id)}`);
    if (r.id !== id) return;
    clearError();
    r.game = g;
    r.index = 0;
    drawReplay();
  } catch (e) {
    showError(e);
    $("replay-board").replaceChildren(make("div", { class: "placeholder", text: "this game cannot be shown" }));
  }
}

function analysisMoveFor(i) {
  // the analysis of the replay's move i (0-based): by index when both list every turn, else by ply
  const r = state.replay;
  const a = r.analysis;
  if (!a || !a.moves || !r.game) return null;
  const moves = r.game.moves || [];
  if (i < 0 || i >= moves.length) return null;
  if (a.moves.some((m) => m.step !== undefined && m.step !== null)) return a.moves.find((m) => m.step === i) || null;
  if (a.moves.length === moves.length) return a.moves[i];
  const ply = moves[i].ply;
  return a.moves.find((m) => m.ply === ply) || null;
}

// The analysed turn that ends at (or runs through) position i: the latest one started before it.
function analysisBefore(i) {
  const a = state.replay.analysis;
  if (!a || !a.moves || i <= 0) return null;
  if (!a.moves.some((m) => m.step !== undefined && m.step !== null)) return analysisMoveFor(i - 1);
  let found = null;
  for (const m of a.moves) if (m.step < i && (!found || m.step > found.step)) found = m;
  if (!found) return null;
  const len = Array.isArray(found.played_steps) ? Math.max(1, found.played_steps.length) : 1;
  return found.step + len >= i ? found : null;
}

function bestSteps(m) {
  if (!m) return null;
  if (Array.isArray(m.best_steps)) return normSteps(m.best_steps);
  if (m.best && typeof m.best === "object" && Array.isArray(m.best.steps)) return normSteps(m.best.steps);
  return null;
}

function bestText(m) {
  if (!m) return "";
  if (m.best && typeof m.best === "object") return m.best.text || "";
  return m.best || "";
}

const MARK_SIGN = { doubtful: "?!", bad: "?", "very bad": "??" };

function goReplay(index) {
  const r = state.replay;
  if (!r.game) return;
  const n = (r.game.positions || []).length - 1;
  r.index = Math.max(0, Math.min(n, index));
  drawReplay();
}

function drawReplay() {
  const r = state.replay;
  const g = r.game;
  if (!g) return;
  const names = g.names || [];
  $("replay-title").textContent = `${g.game || g.kind}: ${names[0] || "?"} vs ${names[1] || "?"} (game ${g.id})`;
  const positions = g.positions || [];
  const moves = g.moves || [];
  const n = positions.length - 1;
  const i = r.index;
  const view = positions[i];
  const lastMove = i > 0 ? moves[i - 1] : null;
  const lastSteps = lastMove ? normSteps(lastMove.steps) : [];
  const arrows = [];
  if (lastSteps.length) arrows.push({ steps: lastSteps, cls: "last-arrow" });
  const nextAnalysis = analysisMoveFor(i);
  const best = bestSteps(nextAnalysis);
  if (best && best.length) arrows.push({ steps: best, cls: "best-arrow", id: "best-move-arrow" });
  renderBoard($("replay-board"), view, { viewer: 0, names, last: lastSteps, arrows });
  $("replay-pos").textContent = `${i} / ${n}`;
  $("btn-first").disabled = $("btn-prev").disabled = i <= 0;
  $("btn-last").disabled = $("btn-next").disabled = i >= n;
  const status = i >= n && g.result ? `${g.result}` : view && view.to_move !== null && view.to_move !== undefined ? `${sideName(g.kind, view.to_move)} (${names[view.to_move] || "?"}) to move` : "";
  $("replay-status").textContent = lastMove ? `${sideName(g.kind, lastMove.player)} played ${lastMove.text}${status ? " — " + status : ""}` : status || "start position";
  $("replay-result").textContent = g.result ? `Result: ${g.result}` : "";

  // the move list, marks from the analysis
  const list = $("replay-moves");
  list.replaceChildren();
  list.appendChild(
    make("li", { class: `replay-move start${i === 0 ? " current" : ""}`, "data-index": 0, onclick: () => goReplay(0) }, [make("span", { class: "mv", text: "start" })]),
  );
  moves.forEach((m, k) => {
    const am = analysisMoveFor(k);
    const mark = am && am.mark ? am.mark : "";
    const li = make("li", {
      class: `replay-move${k + 1 === i ? " current" : ""}${mark ? " mark-" + mark.replace(/\s+/g, "-") : ""}`,
      "data-index": k + 1,
      "data-ply": m.ply,
      title: am ? `best ${bestText(am)}; loss ${fmt(am.loss, 3)}` : "",
    });
    li.appendChild(make("span", { class: "ply", text: `${m.ply ?? k + 1}.` }));
    li.appendChild(make("span", { class: `who side-${m.player}`, text: sideName(g.kind, m.player) }));
    li.appendChild(make("span", { class: "mv", text: m.text }));
    if (mark) li.appendChild(make("span", { class: "mark", text: MARK_SIGN[mark] || mark }));
    li.addEventListener("click", () => goReplay(k + 1));
    list.appendChild(li);
  });
  const cur = list.querySelector(".current");
  if (cur && cur.scrollIntoView) cur.scrollIntoView({ block: "nearest" });

  // analysis lines for the move played here and the one to play next
  const info = $("analysis-info");
  info.replaceChildren();
  if (r.analysis) {
    const unit = (r.analysis.summary && r.analysis.summary.unit) || "";
    const lastA = analysisBefore(i);
    if (lastA) {
      const mark = lastA.mark ? ` — ${lastA.mark}` : "";
      info.appendChild(make("div", { class: `info-line${lastA.mark ? " mark-" + lastA.mark.replace(/\s+/g, "-") : ""}`, text: `played ${lastA.move}: loss ${fmt(lastA.loss, 3)} ${unit}${mark}; best ${bestText(lastA)}` }));
    }
    if (nextAnalysis) {
      info.appendChild(make("div", { class: "info-line best", text: `best here: ${bestText(nextAnalysis)} (value ${fmt(nextAnalysis.best_value, 3)})` }));
    }
  }
  drawCurve();
}

function drawCurve() {
  const r = state.replay;
  const box = $("value-curve-box");
  box.replaceChildren();
  const a = r.analysis;
  if (!a || !a.moves || !a.moves.length || !r.game) return;
  const SVGNS = "http://www.w3.org/2000/svg";
  const svgEl = (tag, attrs, parent) => {
    const e = document.createElementNS(SVGNS, tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
    if (parent) parent.appendChild(e);
    return e;
  };
  const moves = r.game.moves || [];
  // x: the position index after the move (1..n); y: value0 (player 0's view)
  const pts = [];
  moves.forEach((m, k) => {
    const am = analysisMoveFor(k);
    const len = am && Array.isArray(am.played_steps) ? Math.max(1, am.played_steps.length) : 1;
    if (am && Number.isFinite(Number(am.value0))) pts.push({ x: Math.min(moves.length, k + len), y: Number(am.value0), mark: am.mark || "", m: am });
  });
  if (!pts.length) return;
  const unit = (a.summary && a.summary.unit) || "";
  const equity = unit === "equity";
  let lo = 0;
  let hi = 1;
  if (equity) {
    const m = Math.max(1, ...pts.map((p) => Math.abs(p.y)));
    lo = -m;
    hi = m;
  }
  const W = 720;
  const H = 180;
  const P = { l: 44, r: 10, t: 10, b: 24 };
  const n = Math.max(1, moves.length);
  const X = (x) => P.l + ((W - P.l - P.r) * x) / n;
  const Y = (y) => P.t + (H - P.t - P.b) * (1 - (y - lo) / (hi - lo));
  const svg = svgEl("svg", { id: "value-curve", viewBox: `0 0 ${W} ${H}`, class: "value-curve", role: "img", "aria-label": "value curve" }, box);
  svgEl("rect", { x: P.l, y: P.t, width: W - P.l - P.r, height: H - P.t - P.b, class: "curve-bg" }, svg);
  const midY = Y(equity ? 0 : 0.5);
  svgEl("line", { x1: P.l, y1: midY, x2: W - P.r, y2: midY, class: "curve-mid" }, svg);
  for (const v of equity ? [lo, 0, hi] : [0, 0.5, 1]) {
    const t = svgEl("text", { x: P.l - 6, y: Y(v) + 4, "text-anchor": "end", class: "curve-label" }, svg);
    t.textContent = equity ? v.toFixed(1) : `${Math.round(v * 100)}%`;
  }
  const cap = svgEl("text", { x: P.l + 4, y: H - 6, class: "curve-label" }, svg);
  cap.textContent = `${unit || "value"} for ${sideName(r.game.kind, 0)} (${(r.game.names || [])[0] || "player 0"}) after each move`;
  // the area under the curve, then the line
  const line = pts.map((p) => `${X(p.x).toFixed(1)},${Y(p.y).toFixed(1)}`).join(" ");
  const area = `${X(pts[0].x).toFixed(1)},${midY.toFixed(1)} ${line} ${X(pts[pts.length - 1].x).toFixed(1)},${midY.toFixed(1)}`;
  svgEl("polygon", { points: area, class: "curve-area" }, svg);
  svgEl("polyline", { points: line, class: "curve-line" }, svg);
  const cx = X(r.index);
  svgEl("line", { x1: cx, y1: P.t, x2: cx, y2: H - P.b, class: "curve-cursor" }, svg);
  for (const p of pts) {
    const c = svgEl("circle", { cx: X(p.x), cy: Y(p.y), r: p.mark ? 5 : 3, class: `curve-point${p.mark ? " mark-" + p.mark.replace(/\s+/g, "-") : ""}${p.x === r.index ? " current" : ""}`, "data-index": p.x }, svg);
    const title = svgEl("title", {}, c);
    title.textContent = `${p.m.ply}. ${p.m.move}${p.mark ? " (" + p.mark + ")" : ""}: ${p.y.toFixed(3)}`;
  }
  // a click anywhere on the chart jumps to the nearest move
  svg.addEventListener("click", (ev) => {
    const rect = svg.getBoundingClientRect();
    const x = ((ev.clientX - rect.left) / rect.width) * W;
    const k = Math.round(((x - P.l) / (W - P.l - P.r)) * n);
    goReplay(Math.max(0, Math.min(n, k)));
  });
  drawSummary();
}

function drawSummary() {
  const a = state.replay.analysis;
  const box = $("analysis-summary");
  box.replaceChildren();
  if (!a || !a.summary || !a.summary.players) return;
  const s = a.summary;
  const head = ["player", "moves", "doubtful", "bad", "very bad", "avg loss"];
  const hasLuck = s.players.some((p) => p.luck !== undefined);
  if (hasLuck) head.push("luck");
  const table = make("table", { class: "table summary-table" });
  table.appendChild(make("caption", { text: `analysis by ${s.agent || "?"} (${s.unit || ""})` }));
  table.appendChild(make("thead", {}, [make("tr", {}, head.map((h, k) => make("th", { text: h, class: k ? "num" : "" })))]));
  const body = make("tbody");
  for (const p of s.players) {
    const cells = [p.name, p.moves, (p.errors || {}).doubtful, (p.errors || {}).bad, (p.errors || {})["very bad"], fmt(p.average_loss, 4)];
    if (hasLuck) cells.push(p.luck === null || p.luck === undefined ? "" : fmt(p.luck, 3));
    body.appendChild(make("tr", {}, cells.map((c, k) => make("td", { class: k ? "num" : "", text: c ?? "" }))));
  }
  table.appendChild(body);
  box.appendChild(table);
}

async function analyse() {
  const r = state.replay;
  if (!r.game) return;
  const id = r.id;
  const token = ++r.polling;
  const btn = $("btn-analyse");
  const bar = $("progress");
  btn.disabled = true;
  bar.hidden = false;
  bar.max = 1;
  bar.value = 0;
  $("progress-text").textContent = "starting…";
  try {
    const agent = $("analysis-agent").value.trim();
    const j = await api("POST", `/api/arena/games/${encodeURIComponent(id)}/analysis`, agent ? { agent } : {});
    r.job = j.job;
    for (;;) {
      if (token !== r.polling) return;
      const s = await api("GET", `/api/jobs/${encodeURIComponent(j.job)}`);
      if (token !== r.polling) return;
      const total = Number(s.total) || 0;
      const done = Number(s.done) || 0;
      bar.max = Math.max(1, total);
      bar.value = Math.min(done, bar.max);
      $("progress-text").textContent = total ? `${done} / ${total}` : `${done}`;
      if (s.state === "done") {
        r.analysis = s.analysis;
        state.analyses.set(id, s.analysis);
        $("progress-text").textContent = "analysed";
        bar.value = bar.max;
        break;
      }
      if (s.state === "failed") throw new ApiError(s.error || "the analysis failed", 0, s);
      await sleep(400);
    }
    clearError();
    drawReplay();
  } catch (e) {
    showError(e);
    $("progress-text").textContent = "";
    bar.hidden = true;
  } finally {
    if (token === r.polling) btn.disabled = false;
  }
}

// ---------------------------------------------------------------- routing

function route() {
  const hash = location.hash || "#play";
  let tab = "play";
  let replayId = null;
  if (hash.startsWith("#replay/")) {
    tab = "replay";
    replayId = decodeURIComponent(hash.slice("#replay/".length));
  } else if (hash === "#watch") tab = "watch";
  else if (hash === "#arena") tab = "arena";
  state.tab = tab;
  for (const t of ["play", "watch", "arena"]) {
    const on = t === tab || (t === "arena" && tab === "replay");
    $(`tab-${t}`).classList.toggle("active", on);
    $(`tab-${t}`).setAttribute("aria-selected", on ? "true" : "false");
  }
  $("view-game").hidden = !(tab === "play" || tab === "watch");
  $("view-arena").hidden = tab !== "arena";
  $("view-replay").hidden = tab !== "replay";
  if (tab === "play" || tab === "watch") drawGame();
  if (tab === "arena" && state.meta) loadArena();
  if (tab === "replay") openReplay(replayId);
}

function onKey(ev) {
  const target = ev.target;
  const typing = target && (target.tagName === "INPUT" || target.tagName === "SELECT" || target.tagName === "TEXTAREA");
  if (ev.key === "Escape") {
    if (state.tab === "play" && (state.play.chosen.length || state.play.selected !== null)) {
      resetMove();
      ev.preventDefault();
    }
    $("resign-panel").hidden = true;
    return;
  }
  if (typing || state.tab !== "replay") return;
  const r = state.replay;
  if (ev.key === "ArrowLeft") goReplay(r.index - 1);
  else if (ev.key === "ArrowRight") goReplay(r.index + 1);
  else if (ev.key === "Home" || ev.key === "ArrowUp") goReplay(0);
  else if (ev.key === "End" || ev.key === "ArrowDown") goReplay(Infinity);
  else return;
  ev.preventDefault();
}

// ---------------------------------------------------------------- start

async function restore(key, apply) {
  let id = null;
  try {
    id = sessionStorage.getItem(key);
  } catch {
    return;
  }
  if (!id) return;
  try {
    apply(await api("GET", `/api/sessions/${encodeURIComponent(id)}`));
  } catch {
    try {
      sessionStorage.removeItem(key);
    } catch {
      /* ignore */
    }
  }
}

async function start() {
  $("btn-error-close").addEventListener("click", clearError);
  $("play-form").addEventListener("submit", newGame);
  $("watch-form").addEventListener("submit", watchStart);
  $("btn-reset-move").addEventListener("click", resetMove);
  $("btn-undo").addEventListener("click", () => playRequest("undo"));
  $("btn-hint").addEventListener("click", hint);
  $("btn-resign").addEventListener("click", openResign);
  $("btn-resign-confirm").addEventListener("click", confirmResign);
  $("btn-resign-cancel").addEventListener("click", () => ($("resign-panel").hidden = true));
  $("btn-save").addEventListener("click", openSave);
  $("btn-save-confirm").addEventListener("click", () => save(false));
  $("btn-save-replace").addEventListener("click", () => save(true));
  $("btn-save-cancel").addEventListener("click", () => ($("save-panel").hidden = true));
  $("save-name").addEventListener("keydown", (ev) => {
    if (ev.key === "Enter") save(false);
  });
  $("record-link").addEventListener("click", (ev) => {
    if (!state.play.session) ev.preventDefault();
  });
  $("btn-play-turn").addEventListener("click", () => {
    const s = state.play.session;
    const i = Number($("turn-select").value);
    if (s && s.turns && s.turns[i]) submitTurn(s.turns[i]);
  });
  $("btn-watch-step").addEventListener("click", watchStepButton);
  $("btn-watch-pause").addEventListener("click", watchToggle);
  $("arena-game").addEventListener("change", () => {
    state.arena.game = $("arena-game").value;
    state.arena.page = 1;
    loadArena();
  });
  $("btn-arena-refresh").addEventListener("click", () => loadArena());
  $("games-filter").addEventListener("submit", (ev) => {
    ev.preventDefault();
    state.arena.page = 1;
    loadGames();
  });
  $("btn-page-prev").addEventListener("click", () => {
    state.arena.page = Math.max(1, state.arena.page - 1);
    loadGames();
  });
  $("btn-page-next").addEventListener("click", () => {
    state.arena.page += 1;
    loadGames();
  });
  $("btn-first").addEventListener("click", () => goReplay(0));
  $("btn-prev").addEventListener("click", () => goReplay(state.replay.index - 1));
  $("btn-next").addEventListener("click", () => goReplay(state.replay.index + 1));
  $("btn-last").addEventListener("click", () => goReplay(Infinity));
  $("btn-analyse").addEventListener("click", analyse);
  document.addEventListener("keydown", onKey);
  window.addEventListener("hashchange", route);

  route(); // the empty views first, then the meta
  try {
    state.meta = await api("GET", "/api/meta");
  } catch (e) {
    showError(e);
    state.meta = { games: [], agents: {}, db: null };
  }
  setupForms();
  await restore("selfplay.play", (s) => takePlaySession(s));
  await restore("selfplay.watch", (s) => {
    state.watch.session = s;
  });
  route();
}

state.redraw = () => drawGame();
window.selfplayPage = state; // for browser tests and the console: the page's state (read it, do not rely on its shape)
start();
