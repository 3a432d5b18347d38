// hari play: the page. Plain JS and SVG, nothing fetched but this server's API.
"use strict";

const $ = (id) => document.getElementById(id);
const ROOM_COLORS = ["#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94",
  "#f7b6d2", "#dbdb8d", "#9edae5", "#c7c7c7"];
const state = { episode: null, view: null, map: null, chosen: null };

function tabKey(id) { return "hari-tab-" + id; }

// The server's token: from the address `hari play` printed (?token=…), kept in this tab's
// session storage (a reload keeps working) and taken out of the address bar.
const TOKEN_KEY = "hari-token";
(function takeToken() {
  const params = new URLSearchParams(location.search);
  const token = params.get("token");
  if (token === null) return;
  sessionStorage.setItem(TOKEN_KEY, token);
  params.delete("token");
  const query = params.toString();
  history.replaceState(null, "", location.pathname + (query ? "?" + query : ""));
})();

function showError(msg, takeover) {
  const e = $("error");
  e.textContent = msg;
  if (takeover) {
    const b = document.createElement("button");
    b.textContent = "Take the episode over in this tab";
    b.dataset.testid = "takeover";
    b.onclick = () => takeOver(takeover);
    e.appendChild(b);
  }
  e.hidden = false;
}

function clearError() { $("error").hidden = true; $("error").textContent = ""; }

// Every call goes through here: errors from the server are shown as they are (their `code`
// says what happened: "taken_over" offers to take the episode over); a server that does not
// answer gets a message saying what to do.
async function api(method, path, body) {
  const headers = { "Content-Type": "application/json" };
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (token) headers["X-Hari-Token"] = token;
  if (state.episode !== null) {
    const tab = sessionStorage.getItem(tabKey(state.episode));
    if (tab) headers["X-Hari-Tab"] = tab;
  }
  let res;
  try {
    res = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (err) {
    throw { message: "The hari play server is not answering (it was stopped?). Every answer " +
      "you gave before this one is in its log: restart `hari play` with the same options and " +
      "reload this page to go on.", offline: true };
  }
  const data = await res.json().catch(() => ({ error: "the server sent a reply that is not JSON" }));
  if (!res.ok) throw { message: data.error || ("HTTP " + res.status), status: res.status, code: data.code };
  return data;
}

async function run(f) {
  try { clearError(); await f(); } catch (e) {
    const id = state.episode;
    showError(e.message || String(e), e.code === "taken_over" ? id : null);
  }
}

async function init() {
  const info = await api("GET", "/api/info");
  $("server").textContent = info.server + " · log " + info.log + " · trace " + info.trace;
  for (const s of info.splits) {
    const o = document.createElement("option");
    o.value = s.name; o.textContent = s.name + " (" + s.tasks + " tasks)";
    $("split").appendChild(o);
  }
  const id = new URLSearchParams(location.search).get("episode");
  if (id !== null) { state.episode = Number(id); await refresh(); }
}

async function startEpisode(ev) {
  ev.preventDefault();
  const body = { mode: $("mode").value, split: $("split").value };
  if ($("task").value !== "") body.task = Number($("task").value);
  state.episode = null;
  const v = await api("POST", "/api/episodes", body);
  sessionStorage.setItem(tabKey(v.id), v.tab);
  state.episode = v.id; state.map = null; state.chosen = null;
  history.replaceState(null, "", "?episode=" + v.id);
  await show(v);
}

async function takeOver(id) {
  await run(async () => {
    const v = await api("POST", "/api/episodes/" + id + "/takeover");
    sessionStorage.setItem(tabKey(id), v.tab);
    await show(v);
  });
}

async function refresh() { await show(await api("GET", "/api/episodes/" + state.episode)); }

async function show(v) {
  state.view = v;
  $("episode").hidden = false;
  $("title").textContent = "Episode " + v.id + " · " + (v.mode === "assist" ? "you assist the agent" : "you are the agent");
  $("instruction").textContent = v.instruction + " (" + v.split + ", task " + v.task_index + ", house " + v.house + ")";
  const cost = v.history.reduce((a, h) => a + h.cost, 0);
  $("status").textContent = "step " + v.t + " of " + v.horizon + " · goal stack " + v.stack.len +
    " of " + v.stack.capacity + " · cost so far " + cost.toFixed(2);
  showResult(v);
  showHistory(v);
  $("pending").hidden = !v.pending;
  $("agent-controls").hidden = !(v.mode === "agent" && !v.over);
  if (v.mode === "agent") showAgentControls(v);
  if (v.pending) showPending(v.pending);
  const mayMap = v.mode === "assist" || v.over;
  $("map-note").textContent = mayMap ? "" : "The map stays hidden while you play the agent: you see only what it sees. It appears when the episode ends.";
  if (mayMap && !state.map) state.map = await api("GET", "/api/episodes/" + v.id + "/map");
  drawMap(mayMap ? state.map : null, v);
}

function showResult(v) {
  const r = $("result");
  r.hidden = !v.over;
  if (!v.over) return;
  r.className = v.result.success ? "success" : "failure";
  r.textContent = (v.result.success ? "Success" : "Failure") + ": ended by " + v.result.end +
    " after " + v.result.steps + " steps, " + v.result.task_error + " hops from the goal, cost " +
    v.result.total_cost.toFixed(2) + ". Start another episode above.";
}

function showHistory(v) {
  const ol = $("history");
  ol.innerHTML = "";
  for (const h of v.history) {
    const li = document.createElement("li");
    let s = h.asked + (h.intention !== h.asked ? " (carried out: " + h.intention + ")" : "");
    if (h.node !== undefined && h.next_node !== h.node) s += " · " + h.node + " → " + h.next_node;
    if (h.auto_pop) s += " · subgoal popped (its Do budget ran out)";
    li.textContent = s;
    ol.appendChild(li);
  }
}

function showAgentControls(v) {
  const fill = (ul, items) => {
    ul.innerHTML = "";
    for (const t of items) { const li = document.createElement("li"); li.textContent = t; ul.appendChild(li); }
  };
  fill($("state-desc"), v.state_desc.length ? v.state_desc : ["(nothing you recognise)"]);
  fill($("goal-desc"), v.goal_desc);
  $("do-cost").textContent = v.costs.do.toFixed(2);
  const moves = $("moves");
  moves.innerHTML = "";
  v.moves.forEach((t, k) => {
    const b = document.createElement("button");
    b.type = "button"; b.className = "move"; b.dataset.move = k; b.textContent = t;
    b.onclick = () => run(async () => show(await api("POST", "/api/episodes/" + v.id + "/act", { intention: "do", move: k })));
    moves.appendChild(b);
  });
  for (const b of document.querySelectorAll("#requests button")) {
    const i = b.dataset.intention;
    b.disabled = !v.legal.includes(i);
    const c = v.costs[i];
    b.title = c === undefined ? "" : "cost " + c.toFixed(2);
    b.onclick = () => run(async () => show(await api("POST", "/api/episodes/" + v.id + "/act", { intention: i })));
  }
}

function showPending(p) {
  $("question").textContent = p.question;
  const ul = $("candidates");
  ul.innerHTML = "";
  if (p.candidates) {
    for (const c of p.candidates) {
      const li = document.createElement("li");
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox"; box.checked = c.kept; box.dataset.index = c.index;
      label.appendChild(box);
      label.appendChild(document.createTextNode(" " + c.text + (c.index > 0 ? " (" + c.metres + " m)" : "")));
      li.appendChild(label);
      ul.appendChild(li);
    }
    $("sub-choice").textContent = "";
  } else {
    if (state.chosen === null) state.chosen = p.suggested;
    $("sub-choice").textContent = "Subgoal: viewpoint " + state.chosen + (state.chosen === p.suggested ? " (the suggestion)" : "");
  }
  $("send-answer").onclick = () => run(async () => {
    const body = p.candidates
      ? { keep: [...document.querySelectorAll("#candidates input:checked")].map((b) => Number(b.dataset.index)) }
      : { node: state.chosen };
    const v = await api("POST", "/api/episodes/" + state.view.id + "/answer", body);
    state.chosen = null;
    await show(v);
  });
}

const SVG = "http://www.w3.org/2000/svg";
function el(name, attrs, parent) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// Top-down map, one panel per floor side by side; y grows upward in the house, downward on
// screen, hence the flip.
function drawMap(map, v) {
  const svg = $("map");
  svg.innerHTML = "";
  if (!map) return;
  const pad = 1.5, gap = 2;
  const floors = [...Array(map.floors).keys()].map((f) => map.nodes.filter((n) => n.floor === f));
  const boxes = floors.map((ns) => ({
    x0: Math.min(...ns.map((n) => n.x)) - pad, x1: Math.max(...ns.map((n) => n.x)) + pad,
    y0: Math.min(...ns.map((n) => n.y)) - pad, y1: Math.max(...ns.map((n) => n.y)) + pad,
  }));
  let off = 0;
  for (const b of boxes) { b.off = off - b.x0; off += b.x1 - b.x0 + gap; }
  const height = Math.max(...boxes.map((b) => b.y1 - b.y0));
  svg.setAttribute("viewBox", "0 " + (-1) + " " + off + " " + (height + 1));
  const px = (n) => n.x + boxes[n.floor].off;
  const py = (n) => boxes[n.floor].y1 - n.y;
  const node = (i) => map.nodes[i];
  boxes.forEach((b, f) => {
    if (map.floors > 1) el("text", { x: b.x0 + b.off, y: -0.2, class: "floor", "font-size": 0.6 }, svg).textContent = "floor " + (f + 1);
  });
  for (const [a, b] of map.edges) {
    const na = node(a), nb = node(b);
    if (na.floor !== nb.floor) continue;
    el("line", { x1: px(na), y1: py(na), x2: px(nb), y2: py(nb), stroke: "#bbb", "stroke-width": 0.06 }, svg);
  }
  // The path so far.
  const path = [v.start, ...v.history.filter((h) => h.next_node !== h.node).map((h) => h.next_node)];
  if (v.start !== undefined) {
    el("polyline", { points: path.map((i) => px(node(i)) + "," + py(node(i))).join(" "), class: "path", "stroke-width": 0.12 }, svg);
  }
  for (const n of map.nodes) {
    const c = el("circle", { cx: px(n), cy: py(n), r: 0.22, fill: ROOM_COLORS[n.room % ROOM_COLORS.length], class: "node", "data-node": n.id, "stroke-width": 0.04, stroke: "#555" }, svg);
    el("title", {}, c).textContent = "viewpoint " + n.id + " · " + map.rooms[n.room];
    c.onclick = () => {
      if (!state.view || !state.view.pending || state.view.pending.candidates) return;
      state.chosen = n.id;
      showPending(state.view.pending);
      drawMap(state.map, state.view);
    };
  }
  // Each room's name once per floor, at the centre of its viewpoints.
  const rooms = new Map();
  for (const n of map.nodes) {
    const k = n.room + ":" + n.floor;
    const r = rooms.get(k) || { room: n.room, x: 0, y: 0, n: 0 };
    r.x += px(n); r.y += py(n); r.n += 1;
    rooms.set(k, r);
  }
  for (const r of rooms.values()) {
    const t = el("text", { x: r.x / r.n, y: r.y / r.n - 0.35, class: "room", "font-size": 0.42, "text-anchor": "middle" }, svg);
    t.textContent = map.rooms[r.room];
  }
  const ring = (i, color, dash, width) => {
    if (i === undefined || i === null) return;
    el("circle", { cx: px(node(i)), cy: py(node(i)), r: 0.42, fill: "none", stroke: color, "stroke-width": width, "stroke-dasharray": dash, "pointer-events": "none" }, svg);
  };
  ring(v.start, "#2ca02c", "", 0.12);
  ring(v.goal, "#d62728", "", 0.12);
  for (const s of (v.stack_nodes || []).slice(1)) ring(s, "#ff7f0e", "", 0.12);
  if (map.target) {
    const g = node(v.goal);
    const tx = map.target.x + boxes[g.floor].off, ty = boxes[g.floor].y1 - map.target.y;
    el("rect", { x: tx - 0.15, y: ty - 0.15, width: 0.3, height: 0.3, fill: "#8c564b", "pointer-events": "none" }, svg);
  }
  if (v.pending && !v.pending.candidates) {
    ring(v.pending.suggested, "#bcbd22", "0.15 0.1", 0.1);
    ring(state.chosen, "#000", "", 0.08);
  }
  if (v.agent_node !== undefined) {
    const a = node(v.agent_node);
    el("circle", { cx: px(a), cy: py(a), r: 0.3, fill: "#1f77b4", "pointer-events": "none" }, svg);
  }
}

$("new-episode").addEventListener("submit", (ev) => run(() => startEpisode(ev)));
run(init);
