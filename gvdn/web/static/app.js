// The operator's page: draws the plan, shows the dialog, sends the operator's answers.
// It uses only the JSON API of docs/operator.md (and its server-sent events).
"use strict";

const ACTS = [
  { act: "request", key: "r", label: "What do you see?", says: "Which objects can you see around you?" },
  { act: "not_clear", key: "u", label: "Unclear", says: "Sorry, I can't tell where you are." },
  { act: "greeting", key: "h", label: "Hello", says: "Hello! Which objects can you see around you?" },
  { act: "welcome", key: "w", label: "Welcome", says: "You're welcome." },
  { act: "closing", key: "b", label: "Goodbye", says: "Goodbye, good luck! (ends the dialog without directions)" },
];
const PALETTE = ["#cfe3f7", "#fde1c4", "#d6efd0", "#f6d5e5", "#e4dcf5", "#fbf0b9", "#cdeeea",
  "#f3d9cf", "#dfe6c6", "#e0e0e0", "#f9d1d1", "#d2e1ec", "#efe3cf", "#d9d2f0", "#cfe9d8"];
const SVG = "http://www.w3.org/2000/svg";
const HOVER_HINT = "Hover over a room to see what it holds. Careful: the robot also sees objects in neighbouring rooms, through doors.";
const $ = (id) => document.getElementById(id);

const ui = { info: null, plan: null, floor: 0, episode: null, events: null, highlight: null, busy: false };

async function api(method, path, body) {
  const options = { method, headers: { "X-GVDN-Client": "page" } };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const response = await fetch(path, options);
  const data = await response.json().catch(() => ({ error: `HTTP ${response.status}` }));
  if (!response.ok) throw new Error(data.error || `HTTP ${response.status}`);
  return data;
}

function showError(message) { $("error").textContent = message || ""; }

function el(tag, attrs = {}, text) {
  const node = tag.startsWith("svg:") ? document.createElementNS(SVG, tag.slice(4)) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (text !== undefined) node.textContent = text;
  return node;
}

// -- start ---------------------------------------------------------------------------------------

async function start() {
  try {
    ui.info = await api("GET", "/api/info");
    ui.plan = await api("GET", `/api/houses/${encodeURIComponent(ui.info.default_house)}/plan`);
  } catch (e) { showError(`Cannot reach the server: ${e.message}`); return; }
  const robot = ui.info.robots.find((r) => r.name === ui.info.default_robot);
  const select = $("target-select");
  select.append(el("option", { value: "" }, "any target (drawn at random)"));
  for (const t of robot.targets) select.append(el("option", { value: t }, t));
  const wanted = new URLSearchParams(location.search).get("target") || ui.info.default_target;
  if (wanted && robot.targets.includes(wanted)) select.value = wanted;
  $("house-name").textContent = ui.plan.house;
  const floors = $("floors");
  const used = ui.plan.floors.filter((f) => ui.plan.bounds[f.index]);
  for (const f of used) {
    const b = el("button", { type: "button", "data-floor": f.index, "aria-pressed": "false",
      title: "Switch floor (F)" }, `Floor ${f.index + 1}`);
    b.addEventListener("click", () => showFloor(f.index));
    floors.append(b);
  }
  if (used.length > 1) floors.prepend(el("kbd", {}, "F"));
  else floors.hidden = true;
  for (const a of ACTS) {
    const b = el("button", { type: "button", "data-act": a.act, disabled: "", title: `Says: “${a.says}”` });
    b.append(el("kbd", {}, a.key.toUpperCase()), ` ${a.label}`);
    b.addEventListener("click", () => answer({ act: a.act }));
    $("acts").append(b);
  }
  buildRoomButtons();
  $("new-episode").addEventListener("click", newEpisode);
  document.addEventListener("keydown", onKey);
  $("hover-info").textContent = HOVER_HINT;
  introduce();
  showFloor(used.length ? used[0].index : 0);
}

function roomName(room) {
  // rooms of one floor that share a name get their region id, as the operator's API knows them
  const same = ui.plan.rooms.filter((r) => r.name === room.name && r.floors.some((f) => room.floors.includes(f)));
  return same.length > 1 ? `${room.name} (room ${room.id})` : room.name;
}

function buildRoomButtons() {
  const box = $("rooms");
  const floors = [...new Set(ui.plan.rooms.flatMap((r) => r.floors))].sort();
  for (const f of floors) {
    if (floors.length > 1) box.append(el("span", { class: "floor-head" }, `Floor ${f + 1}`));
    for (const room of ui.plan.rooms.filter((r) => r.floors[0] === f)) {
      const b = el("button", { type: "button", "data-room": room.id, disabled: "",
        title: `${roomName(room)}: ${room.categories.join(", ") || "no named objects"}` }, roomName(room));
      b.addEventListener("click", () => answer({ room: room.id }));
      b.addEventListener("mouseenter", () => hoverRoom(room, true));
      b.addEventListener("mouseleave", () => hoverRoom(room, false));
      b.addEventListener("focus", () => hoverRoom(room, true));
      b.addEventListener("blur", () => hoverRoom(room, false));
      box.append(b);
    }
  }
}

function onKey(event) {
  if (event.ctrlKey || event.metaKey || event.altKey) return;
  const tag = (event.target.tagName || "").toLowerCase();
  if (tag === "select" || tag === "input" || tag === "textarea") return;
  const key = event.key.toLowerCase();
  if (key === "n") { event.preventDefault(); newEpisode(); return; }
  if (key === "f") {
    const floors = [...$("floors").querySelectorAll("button")].map((b) => Number(b.dataset.floor));
    if (floors.length > 1) showFloor(floors[(floors.indexOf(ui.floor) + 1) % floors.length]);
    return;
  }
  const act = ACTS.find((a) => a.key === key);
  if (act && waiting()) { event.preventDefault(); answer({ act: act.act }); }
}

// -- the plan ------------------------------------------------------------------------------------

function showFloor(floor) {
  ui.floor = floor;
  for (const b of $("floors").querySelectorAll("button")) b.setAttribute("aria-pressed", String(Number(b.dataset.floor) === floor));
  drawPlan();
}

function drawPlan() {
  const svg = $("plan");
  svg.replaceChildren();
  const plan = ui.plan, f = ui.floor, b = plan.bounds[f];
  if (!b) return;
  svg.setAttribute("viewBox", `${b[0]} ${-b[3]} ${b[2] - b[0]} ${b[3] - b[1]}`);
  svg.setAttribute("aria-label", `Plan of floor ${f + 1}`);
  svg.classList.toggle("answerable", waiting());
  const P = (p) => `${p[0]},${-p[1]}`;
  for (const room of plan.rooms) {
    const cells = room.cells.filter((c) => c.floor === f);
    if (!cells.length) continue;
    const color = PALETTE[room.id % PALETTE.length];
    const g = el("svg:g", { class: "room", tabindex: "0", role: "button", "data-room": room.id,
      "aria-label": `${roomName(room)}, holds ${room.categories.join(", ") || "no named objects"}` });
    for (const c of cells) g.append(el("svg:polygon", { class: "cell", points: c.points.map(P).join(" "), fill: color, stroke: color }));
    const d = room.outline.filter((s) => s.floor === f).map((s) => `M${P(s.from)}L${P(s.to)}`).join("");
    g.append(el("svg:path", { class: "outline", d }));
    g.addEventListener("click", () => answer({ room: room.id }));
    g.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); answer({ room: room.id }); } });
    g.addEventListener("mouseenter", () => hoverRoom(room, true));
    g.addEventListener("mouseleave", () => hoverRoom(room, false));
    g.addEventListener("focus", () => hoverRoom(room, true));
    g.addEventListener("blur", () => hoverRoom(room, false));
    svg.append(g);
  }
  for (const o of plan.objects.filter((o) => o.floor === f && !o.target)) {
    const mentioned = ui.highlight !== null && o.category === ui.highlight;
    svg.append(el("svg:circle", { class: `object${mentioned ? " mentioned" : ""}`, cx: o.at[0], cy: -o.at[1], r: 0.09 }));
    if (mentioned) {
      svg.append(el("svg:circle", { class: "object-ring", cx: o.at[0], cy: -o.at[1], r: 0.3 }));
      svg.append(el("svg:text", { class: "object-label", x: o.at[0], y: -o.at[1] - 0.38 }, o.category));
    }
  }
  for (const room of plan.rooms) {
    for (const at of room.label_at[f] || []) svg.append(el("svg:text", { class: "room-label", x: at[0], y: -at[1] - 0.35 }, roomName(room)));
  }
  drawTarget(svg);
  drawPath(svg);
}

function currentTarget() {
  const name = ui.episode ? ui.episode.target : $("target-select").value;
  return name ? ui.plan.targets.find((t) => t.category === name) : null;
}

function drawTarget(svg) {
  const t = currentTarget();
  const note = $("target-note");
  note.textContent = "";
  const labels = [];  // stars drawn on this floor: [x, y, names]
  for (const target of t ? [t] : ui.plan.targets) {
    const obj = ui.plan.objects.find((o) => o.id === target.object);
    if (!obj) continue;
    if (obj.floor !== ui.floor) {
      if (t) note.textContent = `★ The ${t.category} is on floor ${obj.floor + 1} (press F).`;
      continue;
    }
    svg.append(el("svg:polygon", { class: "target-star", points: starPoints(obj.at[0], -obj.at[1], 0.42, 0.18) }));
    const near = labels.find((l) => Math.hypot(l[0] - obj.at[0], l[1] - obj.at[1]) < 1.0);
    if (near) near[2].push(target.category);
    else labels.push([obj.at[0], obj.at[1], [target.category]]);
  }
  for (const [x, y, names] of labels) {
    svg.append(el("svg:text", { class: "target-label", x, y: -y + 0.75 }, `${names.join(", ")}${t ? " (target)" : ""}`));
  }
}

function starPoints(cx, cy, outer, inner) {
  const pts = [];
  for (let k = 0; k < 10; k++) {
    const r = k % 2 ? inner : outer, a = -Math.PI / 2 + (k * Math.PI) / 5;
    pts.push(`${cx + r * Math.cos(a)},${cy + r * Math.sin(a)}`);
  }
  return pts.join(" ");
}

function drawPath(svg) {
  const e = ui.episode;
  document.querySelector(".path-key").hidden = !(e && e.outcome);
  if (!e || !e.outcome) return;
  const vps = Object.fromEntries(ui.plan.viewpoints.map((v) => [v.id, v]));
  const path = e.outcome.path.map((id) => vps[id]);
  let d = "";
  for (let i = 0; i < path.length; i++) {
    const v = path[i];
    if (v.floor !== ui.floor) continue;
    const prev = path[i - 1];
    d += `${prev && prev.floor === ui.floor ? "L" : "M"}${v.at[0]},${-v.at[1]}`;
  }
  if (d) svg.append(el("svg:path", { class: "path", d }));
  const mark = (v, label, color) => {
    if (v.floor !== ui.floor) return;
    svg.append(el("svg:circle", { class: "path-mark", cx: v.at[0], cy: -v.at[1], r: 0.26, fill: color }));
    svg.append(el("svg:text", { class: "path-text", x: v.at[0], y: -v.at[1] }, label));
  };
  mark(path[0], "S", "#c2185b");
  mark(path[path.length - 1], "E", e.outcome.success ? "#2e7d32" : "#6b7480");
}

function introduce() {
  const li = el("li", { class: "outcome intro" });
  li.append(el("h2", {}, "How it works"));
  const steps = el("ol");
  for (const text of [
    "Press N (or “New episode”). The robot greets you and tells you, one object at a time, what it sees around it.",
    "Answer each message with a button below. Hover over rooms to see what they hold.",
    "Once you think you know, click the robot's room on the plan (or its button). The robot gets up to three directions from there towards the ★ target, moves, and may ask again.",
    "You never see where the robot is until the episode ends; then its path is drawn.",
  ]) steps.append(el("li", {}, text));
  li.append(steps);
  $("chat").replaceChildren(li);
}

function hoverRoom(room, on) {
  for (const g of document.querySelectorAll(`[data-room="${room.id}"]`)) g.classList.toggle("hot", on);
  $("hover-info").textContent = on
    ? `${roomName(room)} (floor ${room.floors.map((f) => f + 1).join(", ") || "?"}) holds: ${room.categories.join(", ") || "no named objects"}.`
    : HOVER_HINT;
}

// -- the episode ---------------------------------------------------------------------------------

function waiting() { return !!ui.episode && ui.episode.status === "waiting_for_operator" && !ui.busy; }

async function newEpisode() {
  showError("");
  if (ui.events) ui.events.close();
  const body = { house: ui.info.default_house };
  if ($("target-select").value) body.target = $("target-select").value;
  // ?seed=N fixes the episode, ?operator=NAME names the person in the log (e.g. a participant id)
  const params = new URLSearchParams(location.search);
  if (params.has("seed")) body.seed = Number(params.get("seed"));
  if (params.has("operator")) body.operator = params.get("operator");
  try {
    ui.busy = true;
    render(await api("POST", "/api/episodes", body));
  } catch (e) { showError(e.message); return; } finally { ui.busy = false; }
  render(ui.episode);
  listen(ui.episode.id);
}

function listen(id) {
  const events = new EventSource(`/api/episodes/${id}/events`);
  ui.events = events;
  events.addEventListener("episode", (msg) => {
    const view = JSON.parse(msg.data);
    if (ui.episode && view.id === ui.episode.id) render(view);
    if (view.status === "finished") events.close();
  });
}

async function answer(body) {
  showError("");
  if (!ui.episode) { showError("Start an episode first (N)."); return; }
  if (!waiting()) { showError(ui.episode.status === "finished" ? "The episode is over: start a new one (N)." : "Wait: the robot is moving."); return; }
  try {
    ui.busy = true;
    // the turn answered: the server refuses a stale or repeated answer (409)
    render(await api("POST", `/api/episodes/${ui.episode.id}/operator`, { ...body, turn: ui.episode.turn }));
  } catch (e) { showError(e.message); } finally { ui.busy = false; render(ui.episode); }
}

function render(view) {
  const old = ui.episode;
  ui.episode = view;
  const status = $("status");
  status.className = "";
  if (view.status === "waiting_for_operator") {
    status.textContent = `Your turn: answer the robot (step ${view.steps} of ${view.max_steps}).`;
    status.classList.add("waiting");
  } else if (view.status === "robot_moving") {
    const who = view.robot === "terminal" ? "The robot (a person at the server's terminal) is deciding…" : "The robot is moving…";
    status.textContent = `${who} (step ${view.steps} of ${view.max_steps})`;
    status.classList.add("moving");
  } else {
    const ok = view.outcome && view.outcome.success;
    status.textContent = ok ? `Success: the robot found the ${view.target}.` : "Episode over: the robot did not find the target.";
    status.classList.add(ok ? "success" : "failure");
  }
  for (const b of document.querySelectorAll("#acts button, #rooms button")) b.disabled = !waiting();
  const last = view.messages[view.messages.length - 1];
  ui.highlight = waiting() && last && last.speaker === "robot" ? (last.frame.inform_slots.object || null) : null;
  if (!old || old.id !== view.id || old.messages.length !== view.messages.length || old.status !== view.status) renderChat(view);
  drawPlan();
}

function renderChat(view) {
  const chat = $("chat");
  chat.replaceChildren();
  chat.append(el("li", { class: "divider" }, `Find the ${view.target}. Robot: ${view.robot}.`));
  let dialog = 0;
  for (const m of view.messages) {
    if (m.dialog !== dialog) {
      dialog = m.dialog;
      chat.append(el("li", { class: "divider" }, `— dialog ${dialog} —`));
    }
    const li = el("li", { class: `msg ${m.speaker}` });
    li.append(el("span", { class: "who" }, m.speaker === "robot" ? "Robot" : "You"));
    const bubble = el("span", { class: "bubble", tabindex: "0", title: `act: ${m.act}` }, m.text);
    const object = m.speaker === "robot" ? m.frame.inform_slots.object : null;
    if (object) {
      bubble.addEventListener("mouseenter", () => { ui.highlight = object; drawPlan(); });
      bubble.addEventListener("focus", () => { ui.highlight = object; drawPlan(); });
    }
    li.append(bubble, el("span", { class: "act" }, `act: ${m.act}`));
    chat.append(li);
  }
  if (view.status === "robot_moving" && view.messages.length) chat.append(el("li", { class: "divider" }, "The robot is moving…"));
  if (view.outcome) chat.append(outcomeItem(view));
  chat.scrollTop = chat.scrollHeight;
}

function outcomeItem(view) {
  const o = view.outcome;
  const li = el("li", { class: "outcome" });
  li.append(el("h2", {}, o.success ? `✔ The robot reached the ${view.target} in ${o.steps} steps.` : `✘ ${o.reason}.`));
  if (o.error) li.append(el("div", { class: "error" }, `Error: ${o.error}.`));
  li.append(el("div", {}, `It started ${o.optimal_distance} actions from the target, in the ${o.start.room.name}; its path is drawn on the plan (S → E).`));
  const list = el("ul");
  for (const d of o.dialog_results) {
    const chose = d.believed_room ? `you chose the ${d.believed_room.name}` : "no room chosen";
    const verdict = d.believed_room ? (d.success ? "correct" : (d.believed_room.id === d.true_room.id ? "correct room, but no directions" : "wrong room: the directions misled")) : "no directions";
    list.append(el("li", {}, `Dialog ${d.dialog} (step ${d.step}): ${chose}; the robot was in the ${d.true_room.name} — ${verdict}.`));
  }
  li.append(list);
  li.append(el("div", {}, "Press N for a new episode."));
  return li;
}

start();
