// The episode viewer: draws one or two trials (docs/viewer.md) as SVG, step by step.
// The drawn state is also written into the DOM as data attributes, and the step is in
// the URL fragment (#step=K), so a headless browser can be checked against the trace.
// A pair's trace (version 1) and a team's (version 2) take one path: each state is read
// into one list of agents {name, kind, label, colour, home, pos, has_box, tiredness}.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("trial-data").textContent);
  const TRIALS = DATA.trials;
  const LAYOUT = DATA.layout;
  const TEAM = Boolean(LAYOUT.team);
  const HORIZON = Math.max(...TRIALS.map((t) => t.steps.length));
  const CELL = 60, LEFT = 56, TOP = 22;
  const FLOOR = TEAM ? LAYOUT.floor_rows : 1; // a team's homes stack down the floor
  // row 2 (empty floor) is thin; rows 3 .. 3 + FLOOR - 1 are the floor
  const ROW_Y = [0, 1, 2, ...Array.from({ length: FLOOR }, (_, f) => 2.45 + f)].map((r) => TOP + r * CELL);
  const NS = "http://www.w3.org/2000/svg";
  // The agents in the joint action's order (robots first), as the layout names them; a
  // pair's are "robot" and "human", its data attributes and status keys as ever.
  const ORDER = TEAM ? LAYOUT.agents : [
    { name: "robot", kind: "robot", label: "R", colour: "var(--robot)", home: LAYOUT.places.robot_home },
    { name: "human", kind: "human", label: "H", colour: "var(--human)", home: LAYOUT.places.human_home },
  ];
  const KINDS = ["human", "robot"];
  const DRAW = [...ORDER].sort((a, b) => KINDS.indexOf(a.kind) - KINDS.indexOf(b.kind) || (a.index || 0) - (b.index || 0));
  const HUMANS = DRAW.filter((a) => a.kind === "human");
  const BY_NAME = Object.fromEntries(ORDER.map((a) => [a.name, a]));
  const BAD = ["human_failed", "drift", "robot_error", "collision", "box_lost", "failed", "yielded"];
  const GOOD = ["human_delivered", "robot_delivered", "human_rested", "delivered", "rested"];
  const WORDS = {
    human_failed: "human failed", drift: "drift", robot_error: "robot error",
    collision: "collision", box_lost: "box lost", arrived: "box arrived",
    human_picked: "human picked up", robot_picked: "robot picked up",
    human_delivered: "human delivered", robot_delivered: "robot delivered",
    human_rested: "human rested",
    // a team's kinds of event, after the agent's label (version 2: "human_1:failed")
    failed: "failed", yielded: "yielded", picked: "picked up", delivered: "delivered",
    rested: "rested",
  };
  let step = 0;
  let timer = null;

  function svg(tag, attrs, parent) {
    const el = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
    if (parent) parent.appendChild(el);
    return el;
  }
  function html(tag, attrs, parent, text) {
    const el = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
    if (text !== undefined) el.textContent = text;
    if (parent) parent.appendChild(el);
    return el;
  }
  function place(pos, agent) {
    // (column, row) on the grid, as taskstream/conveyor/render.py's grid_position; a
    // team's "home" is the agent's own
    if (typeof pos === "number") return [pos, 1];
    if (pos === "home") return agent.home;
    if (pos in LAYOUT.places) return LAYOUT.places[pos];
    return pos === "rest" ? [Math.max(0, LAYOUT.n - 2), 3] : agent.home;
  }
  function xy(col, row) { return [LEFT + col * CELL + CELL / 2, ROW_Y[row] + CELL / 2]; }
  function lift(row) { return row >= 3 ? 6 : 0; } // above a floor place's label
  function stateAt(trial, k) {
    return k === 0 ? trial.steps[0].state : trial.steps[k - 1].next_state;
  }
  function agentsOf(s) {
    // every agent of a state, either version, in the drawing order (humans first)
    return DRAW.map((a) => {
      const own = TEAM ? (a.kind === "human" ? s.humans : s.robots)[a.index] : s[a.name];
      return Object.assign({}, a, { pos: own.pos, has_box: own.has_box,
        tiredness: own.tiredness, since_rest: own.time_since_rest });
    });
  }
  function actionOf(st, agent) {
    return TEAM ? st.actions[agent.name] : st[agent.name + "_action"];
  }
  function eventParts(e) {
    // [the agent, or null for the whole step, and the kind]
    const at = e.indexOf(":");
    return at < 0 ? [null, e] : [BY_NAME[e.slice(0, at)] || null, e.slice(at + 1)];
  }
  function spread(k, m) {
    // the k-th of m agents at one place: [dx, dy, scale], so all of them show
    if (m <= 1) return [0, 0, 1];
    if (m === 2) return [k ? 12 : -12, 0, 1];
    if (m <= 4) return [k % 2 ? 13 : -13, k < 2 ? -12 : 12, 0.7];
    const cols = Math.ceil(m / 2);
    return [((k % cols) - (cols - 1) / 2) * 15, k < cols ? -12 : 12, 0.45];
  }
  function actionTarget(action) {
    if (action.startsWith("goto_") && action !== "goto_drop") return Number(action.slice(5));
    if (action === "goto_drop") return "drop";
    return null;
  }

  function buildBoard(trial, index) {
    const n = LAYOUT.n;
    const box = html("section", { class: "board", id: "board-" + index }, document.getElementById("boards"));
    const head = html("h2", {}, box);
    html("span", {}, head, (TRIALS.length > 1 ? "ABCD"[index] + ": " : "") + trial.header.allocator.label);
    html("span", { class: "score" }, head,
      "total " + trial.header.total_reward.toFixed(2) + " · seed " + trial.header.seed);
    const width = LEFT + n * CELL + 8, height = ROW_Y[ROW_Y.length - 1] + CELL + 4;
    const g = svg("svg", { class: "grid", viewBox: `0 0 ${width} ${height}`, "data-trial": index }, box);
    ["belt", "pickup", "", "floor"].forEach((label, row) => {
      if (label) svg("text", { x: 4, y: ROW_Y[row] + CELL / 2 + 4 }, g).textContent = label;
    });
    for (let j = 0; j < n; j++) {
      svg("rect", { class: "belt-cell", x: LEFT + j * CELL + 2, y: TOP + 2, width: CELL - 4, height: CELL - 4 }, g);
      svg("text", { x: LEFT + j * CELL + CELL / 2 - 3, y: TOP - 6 }, g).textContent = j;
      svg("rect", { class: "pickup", x: LEFT + j * CELL + 6, y: ROW_Y[1] + 6, width: CELL - 12, height: CELL - 12, rx: 6 }, g);
    }
    const names = { human_home: "human home", drop: "drop-off", robot_home: "robot home", rest: "rest" };
    const places = Object.entries(names).filter(([name]) => name in LAYOUT.places)
      .map(([name, label]) => [name, label, LAYOUT.places[name]]);
    if (TEAM) for (const a of DRAW) places.push([a.name + ":home", a.label + " home", a.home]);
    for (const [name, label, [c, r]] of places) {
      const p = svg("g", { class: "place", "data-place": name, "data-col": c, "data-row": r }, g);
      svg("rect", { x: LEFT + c * CELL + 3, y: ROW_Y[r] + 3, width: CELL - 6, height: CELL - 6, rx: 4 }, p);
      svg("text", { x: LEFT + c * CELL + CELL / 2, y: ROW_Y[r] + CELL - 7, "text-anchor": "middle" }, p).textContent = label;
    }
    const dynamic = svg("g", { class: "dynamic" }, g);
    const status = html("dl", { class: "status", "data-trial": index }, box);
    const root = html("div", { class: "root-box" }, box);
    return { trial, index, box, g: dynamic, status, root };
  }

  function drawAgent(parent, agent, action, [dx, dy, scale]) {
    const [c, r] = place(agent.pos, agent);
    const [x0, y0] = xy(c, r);
    const x = x0 + dx, y = y0 - lift(r) + dy;
    const attrs = {
      class: "agent " + agent.kind, "data-agent": agent.name, "data-kind": agent.kind,
      "data-label": agent.label, "data-pos": String(agent.pos), "data-col": c, "data-row": r,
      "data-has-box": String(agent.has_box), "data-action": action || "",
    };
    if (agent.kind === "human") attrs["data-tiredness"] = agent.tiredness.toFixed(4);
    const a = svg("g", attrs, parent);
    a.style.setProperty("--agent", agent.colour);
    const tip = `${agent.name} at ${agent.pos}` + (agent.has_box ? ", carrying a box" : "") +
      (agent.kind === "human" ? `, tiredness ${agent.tiredness.toFixed(3)}` : "") + (action ? `; ${action}` : "");
    svg("title", {}, a).textContent = tip;
    const s = scale;
    if (agent.kind === "human") svg("circle", { cx: x, cy: y, r: 17 * s }, a);
    else svg("rect", { class: "body", x: x - 16 * s, y: y - 16 * s, width: 32 * s, height: 32 * s, rx: 5 * s }, a);
    const label = svg("text", { x: x, y: y + (agent.label.length > 1 ? 4 : 5) * s, "text-anchor": "middle" }, a);
    label.textContent = agent.label;
    label.style.fontSize = ((agent.label.length > 1 ? 12.5 : 15) * s).toFixed(1) + "px";
    if (agent.has_box) svg("rect", { class: "carried", x: x + 8 * s, y: y - 22 * s, width: 13 * s, height: 13 * s, rx: 2 }, a);
  }

  function drawTarget(parent, agent, action, k) {
    // the k-th ring at a target place is drawn inside the one before, so each shows
    const target = actionTarget(action);
    if (target === null) return;
    const [c, r] = place(target, agent);
    const [x, y] = xy(c, r);
    const ring = svg("circle", { class: "target " + agent.kind, cx: x, cy: y - lift(r), r: Math.max(8, 22 - 4 * k),
      "data-target": String(target), "data-target-agent": agent.name }, parent);
    ring.style.setProperty("--agent", agent.colour);
  }

  function drawBoard(b, k) {
    const trial = b.trial;
    const last = trial.steps.length;
    const kk = Math.min(k, last);
    const s = stateAt(trial, kk);
    const st = kk > 0 ? trial.steps[kk - 1] : null;
    b.g.replaceChildren();
    s.belt.forEach((bit, j) => {
      if (bit) svg("rect", { class: "box", "data-cell": j, x: LEFT + j * CELL + 16, y: TOP + 16, width: CELL - 32, height: CELL - 32, rx: 3 }, b.g);
    });
    const agents = agentsOf(s);
    const at = {};
    for (const a of agents) (at[String(place(a.pos, a))] ||= []).push(a);
    for (const group of Object.values(at)) {
      group.forEach((a, k) => drawAgent(b.g, a, st ? actionOf(st, a) : "", spread(k, group.length)));
    }
    if (st) { // over the agents: a ring inside another (a conflict to come) stays in sight
      const rings = {};
      for (const a of agents) {
        const target = actionTarget(actionOf(st, a));
        if (target === null) continue;
        const key = String(place(target, a));
        rings[key] = (rings[key] || 0) + 1;
        drawTarget(b.g, a, actionOf(st, a), rings[key] - 1);
      }
    }
    b.box.classList.toggle("parted", DATA.parting !== null && k >= DATA.parting);

    const ds = b.status.dataset;
    ds.step = kk;
    ds.timeStep = s.time_step;
    ds.belt = s.belt.join("");
    ds.packed = s.packed;
    ds.missed = s.missed;
    const humans = agents.filter((a) => a.kind === "human");
    ds.tiredness = humans.map((a) => a.tiredness.toFixed(4)).join(" ");
    if (TEAM) {
      ds.agents = ORDER.map((a) => a.name).join(" ");
      ds.actions = st ? ORDER.map((a) => `${a.name}=${actionOf(st, a)}`).join(" ") : "";
    } else {
      ds.robotAction = st ? st.robot_action : "";
      ds.humanAction = st ? st.human_action : "";
    }
    ds.reward = st ? st.reward.toFixed(4) : "";
    ds.total = (st ? st.total : 0).toFixed(4);
    ds.events = st ? st.events.join(" ") : "";
    b.status.replaceChildren();
    const row = (term, value) => {
      html("dt", {}, b.status, term);
      const dd = html("dd", {}, b.status);
      if (typeof value === "string") dd.textContent = value; else dd.appendChild(value);
      return dd;
    };
    row("step", `${kk} of ${last}` + (k > last ? " (trial over)" : ""));
    const joint = document.createElement("span");
    if (st) {
      ORDER.forEach((a, i) => {
        if (i) joint.append(" · ");
        const who = html("span", { class: "who" }, joint, TEAM ? a.label : a.name);
        who.style.setProperty("--agent", a.colour);
        joint.append(" " + actionOf(st, a));
      });
    } else joint.textContent = "— (the start)";
    row("joint action", joint);
    const ev = document.createElement("span");
    if (st && st.events.length) {
      for (const e of st.events) {
        const [who, kind] = eventParts(e);
        const cls = BAD.includes(kind) ? "event bad" : GOOD.includes(kind) ? "event good" : "event";
        const attrs = { class: cls, "data-event": e };
        if (who) attrs["data-event-agent"] = who.name;
        html("span", attrs, ev, (who ? who.label + " " : "") + (WORDS[kind] || kind));
      }
    } else ev.textContent = st ? "nothing of note" : "—";
    row("outcome", ev);
    row("reward", st ? (st.reward >= 0 ? "+" : "") + st.reward.toFixed(2) : "—");
    row("running total", (st ? st.total : 0).toFixed(2));
    row("packed · missed", `${s.packed} · ${s.missed}`);
    row("tiredness", humans.map((a) => (TEAM ? a.label + " " : "") +
      `${a.tiredness.toFixed(3)} (${a.since_rest} steps since rest)`).join(" · "));
    drawRoot(b, st);
  }

  function drawRoot(b, st) {
    b.root.replaceChildren();
    if (!st || !st.root) return;
    const t = html("table", { class: "root" }, b.root);
    html("caption", {}, t, `search before step ${st.step}: the root's top joint actions`);
    const h = html("tr", {}, html("thead", {}, t));
    for (const a of ORDER) html("th", { class: "act" }, h, TEAM ? a.label : a.name);
    for (const c of ["visits", "mean return"]) html("th", {}, h, c);
    const body = html("tbody", {}, t);
    for (const e of st.root.slice(0, 6)) {
      const acts = ORDER.map((a) => (TEAM ? e.actions[a.name] : e[a.name]));
      const chosen = ORDER.every((a, i) => acts[i] === actionOf(st, a));
      const tr = html("tr", chosen ? { class: "chosen" } : {}, body);
      for (const v of acts) html("td", { class: "act" }, tr, v);
      for (const v of [String(e.visits), e.mean_return.toFixed(3)]) html("td", {}, tr, v);
    }
  }

  function buildChart() {
    const chart = document.getElementById("chart");
    const W = 460, H = 200, L = 30, R = 10, T = 10, B = 24;
    const maxT = LAYOUT.max_tiredness;
    chart.setAttribute("viewBox", `0 0 ${W} ${H}`);
    const x = (k) => L + (k / HORIZON) * (W - L - R);
    const y = (v) => T + (1 - v / maxT) * (H - T - B);
    for (let v = 0; v <= maxT; v++) {
      svg("line", { class: "grid-line", x1: L, x2: W - R, y1: y(v), y2: y(v) }, chart);
      svg("text", { x: L - 6, y: y(v) + 3, "text-anchor": "end" }, chart).textContent = v;
    }
    for (let k = 0; k <= HORIZON; k += Math.max(1, Math.round(HORIZON / 10))) {
      svg("text", { x: x(k), y: H - 8, "text-anchor": "middle" }, chart).textContent = k;
    }
    svg("line", { class: "axis", x1: L, x2: W - R, y1: y(0), y2: y(0) }, chart);
    // one line a human and a trial: one human's lines coloured by trial (a pair's), several
    // humans' by human, the second trial's dashed
    const colors = ["#d9534f", "#2f6fb5"];
    const many = HUMANS.length > 1;
    if (many) {
      const title = document.querySelector(".chart-box h2");
      if (title) title.textContent = "The humans' tiredness";
      chart.setAttribute("aria-label", "each human's tiredness over the trial");
    }
    TRIALS.forEach((trial, i) => {
      for (const human of HUMANS) {
        const pts = [];
        for (let k = 0; k <= trial.steps.length; k++) {
          const who = agentsOf(stateAt(trial, k)).find((a) => a.name === human.name);
          pts.push(`${x(k)},${y(who.tiredness)}`);
        }
        const colour = many ? human.colour : colors[i % 2];
        svg("polyline", { points: pts.join(" "), fill: "none", stroke: colour, "stroke-width": 2,
          "stroke-dasharray": i ? "5 3" : "", "data-trial": i, "data-human": human.name }, chart);
        if (TRIALS.length > 1 || many) {
          const text = (TRIALS.length > 1 ? "ABCD"[i] + ": " + trial.header.allocator.label : "") +
            (many ? (TRIALS.length > 1 ? " · " : "") + human.label : "");
          const key = html("span", { class: "key", "data-trial": i, "data-human": human.name },
            document.getElementById("legend"), text);
          key.style.color = colour;
          key.classList.add(i ? "dashed" : "solid");
        }
      }
    });
    if (DATA.parting !== null) {
      svg("line", { class: "parting", x1: x(DATA.parting), x2: x(DATA.parting), y1: T, y2: y(0) }, chart);
    }
    const now = svg("line", { class: "now", y1: T, y2: y(0) }, chart);
    return (k) => { now.setAttribute("x1", x(k)); now.setAttribute("x2", x(k)); };
  }

  const boards = TRIALS.map(buildBoard);
  const moveChart = buildChart();
  const slider = document.getElementById("slider");
  slider.max = HORIZON;
  if (DATA.parting !== null) {
    const mark = html("span", { id: "parting-mark", "data-step": DATA.parting }, document.getElementById("marks"),
      `\u25B2 paths part at step ${DATA.parting}`);
    mark.style.left = (100 * DATA.parting / HORIZON) + "%";
    const p = document.getElementById("parting");
    p.hidden = false;
    p.dataset.step = DATA.parting;
    p.textContent = `Same seed, same boxes and draws: the two trials are identical until step ` +
      `${DATA.parting}, where the allocators choose different joint actions.`;
  } else if (TRIALS.length > 1) {
    const p = document.getElementById("parting");
    p.hidden = false;
    p.textContent = "The two allocators chose the same joint action at every step.";
  }

  function show(k, fromHash) {
    step = Math.max(0, Math.min(HORIZON, k));
    slider.value = step;
    document.body.dataset.step = step;
    document.getElementById("counter").textContent = `step ${step} / ${HORIZON}`;
    boards.forEach((b) => drawBoard(b, step));
    moveChart(step);
    if (!fromHash) {
      try { history.replaceState(null, "", "#step=" + step); } catch (e) { /* file: URLs */ }
    }
  }
  function fromHash() {
    const m = /^#step=(.*)$/.exec(location.hash);
    if (!m) return DATA.start;
    const k = Number(m[1]);
    const err = document.getElementById("error");
    if (!Number.isInteger(k) || k < 0 || k > HORIZON) {
      err.hidden = false;
      err.textContent = `#step=${m[1]}: out of range; allowed: an integer 0 .. ${HORIZON}`;
      return 0;
    }
    err.hidden = true;
    return k;
  }
  function pause() {
    if (timer) clearInterval(timer);
    timer = null;
    document.getElementById("play").innerHTML = "&#x25B6; play";
  }
  function play() {
    if (timer) return pause();
    if (step >= HORIZON) show(0);
    document.getElementById("play").innerHTML = "&#x23F8; pause";
    timer = setInterval(() => { if (step >= HORIZON) pause(); else show(step + 1); }, 700);
  }
  document.getElementById("first").onclick = () => { pause(); show(0); };
  document.getElementById("prev").onclick = () => { pause(); show(step - 1); };
  document.getElementById("next").onclick = () => { pause(); show(step + 1); };
  document.getElementById("play").onclick = play;
  slider.oninput = () => { pause(); show(Number(slider.value)); };
  window.addEventListener("hashchange", () => show(fromHash(), true));
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" && e.key !== " ") return;
    if (e.key === "ArrowRight") { pause(); show(step + 1); }
    else if (e.key === "ArrowLeft") { pause(); show(step - 1); }
    else if (e.key === "Home") { pause(); show(0); }
    else if (e.key === "End") { pause(); show(HORIZON); }
    else if (e.key === " ") { e.preventDefault(); play(); }
  });
  show(fromHash(), true);
})();
