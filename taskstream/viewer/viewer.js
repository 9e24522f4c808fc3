// The episode viewer: draws one or two trials (docs/viewer.md) as SVG, step by step.
// The drawn state is also written into the DOM as data attributes, and the step is in
// the URL fragment (#step=K), so a headless browser can be checked against the trace.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("trial-data").textContent);
  const TRIALS = DATA.trials;
  const LAYOUT = DATA.layout;
  const HORIZON = Math.max(...TRIALS.map((t) => t.steps.length));
  const CELL = 60, LEFT = 56, TOP = 22;
  const ROW_Y = [0, 1, 2, 2.45].map((r) => TOP + r * CELL); // row 2 (empty floor) is thin
  const NS = "http://www.w3.org/2000/svg";
  const BAD = ["human_failed", "drift", "robot_error", "collision", "box_lost"];
  const GOOD = ["human_delivered", "robot_delivered", "human_rested"];
  const WORDS = {
    human_failed: "human failed", drift: "drift", robot_error: "robot error",
    collision: "collision", box_lost: "box lost", arrived: "box arrived",
    human_picked: "human picked up", robot_picked: "robot picked up",
    human_delivered: "human delivered", robot_delivered: "robot delivered",
    human_rested: "human rested",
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
  function place(pos) {
    // (column, row) on the grid, as taskstream/conveyor/render.py's grid_position
    if (typeof pos === "number") return [pos, 1];
    return LAYOUT.places[pos];
  }
  function xy(col, row) { return [LEFT + col * CELL + CELL / 2, ROW_Y[row] + CELL / 2]; }
  function stateAt(trial, k) {
    return k === 0 ? trial.steps[0].state : trial.steps[k - 1].next_state;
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
    const width = LEFT + n * CELL + 8, height = ROW_Y[3] + CELL + 4;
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
    for (const [name, label] of Object.entries(names)) {
      if (!(name in LAYOUT.places)) continue;
      const [c, r] = LAYOUT.places[name];
      const p = svg("g", { class: "place", "data-place": name, "data-col": c, "data-row": r }, g);
      svg("rect", { x: LEFT + c * CELL + 3, y: ROW_Y[r] + 3, width: CELL - 6, height: CELL - 6, rx: 4 }, p);
      svg("text", { x: LEFT + c * CELL + CELL / 2, y: ROW_Y[r] + CELL - 7, "text-anchor": "middle" }, p).textContent = label;
    }
    const dynamic = svg("g", { class: "dynamic" }, g);
    const status = html("dl", { class: "status", "data-trial": index }, box);
    const root = html("div", { class: "root-box" }, box);
    return { trial, index, box, g: dynamic, status, root };
  }

  function drawAgent(parent, who, agent, offset) {
    const [c, r] = place(agent.pos);
    const [x0, y0] = xy(c, r);
    const x = x0 + offset, y = y0 - (r === 3 ? 6 : 0);
    const a = svg("g", {
      class: "agent " + who, "data-agent": who, "data-pos": String(agent.pos),
      "data-col": c, "data-row": r, "data-has-box": String(agent.has_box),
    }, parent);
    if (who === "human") svg("circle", { cx: x, cy: y, r: 17 }, a);
    else svg("rect", { class: "body", x: x - 16, y: y - 16, width: 32, height: 32, rx: 5 }, a);
    svg("text", { x: x, y: y + 5, "text-anchor": "middle" }, a).textContent = who === "human" ? "H" : "R";
    if (agent.has_box) svg("rect", { class: "carried", x: x + 8, y: y - 22, width: 13, height: 13, rx: 2 }, a);
  }

  function drawTarget(parent, who, action, offset) {
    const target = actionTarget(action);
    if (target === null) return;
    const [c, r] = place(target);
    const [x, y] = xy(c, r);
    svg("circle", { class: "target " + who, cx: x + offset, cy: y - (r === 3 ? 6 : 0), r: 22,
      "data-target": String(target) }, parent);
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
    const shared = String(s.human.pos) === String(s.robot.pos);
    if (st) {
      drawTarget(b.g, "human", st.human_action, shared ? -12 : 0);
      drawTarget(b.g, "robot", st.robot_action, shared ? 12 : 0);
    }
    drawAgent(b.g, "human", s.human, shared ? -12 : 0);
    drawAgent(b.g, "robot", s.robot, shared ? 12 : 0);
    b.box.classList.toggle("parted", DATA.parting !== null && k >= DATA.parting);

    const ds = b.status.dataset;
    ds.step = kk;
    ds.timeStep = s.time_step;
    ds.belt = s.belt.join("");
    ds.packed = s.packed;
    ds.missed = s.missed;
    ds.tiredness = s.human.tiredness.toFixed(4);
    ds.robotAction = st ? st.robot_action : "";
    ds.humanAction = st ? st.human_action : "";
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
    row("joint action", st ? `robot ${st.robot_action} · human ${st.human_action}` : "— (the start)");
    const ev = document.createElement("span");
    if (st && st.events.length) {
      for (const e of st.events) {
        const cls = BAD.includes(e) ? "event bad" : GOOD.includes(e) ? "event good" : "event";
        html("span", { class: cls, "data-event": e }, ev, WORDS[e] || e);
      }
    } else ev.textContent = st ? "nothing of note" : "—";
    row("outcome", ev);
    row("reward", st ? (st.reward >= 0 ? "+" : "") + st.reward.toFixed(2) : "—");
    row("running total", (st ? st.total : 0).toFixed(2));
    row("packed · missed", `${s.packed} · ${s.missed}`);
    row("tiredness", `${s.human.tiredness.toFixed(3)} (${s.human.time_since_rest} steps since rest)`);
    drawRoot(b, st);
  }

  function drawRoot(b, st) {
    b.root.replaceChildren();
    if (!st || !st.root) return;
    const t = html("table", { class: "root" }, b.root);
    html("caption", {}, t, `search before step ${st.step}: the root's top joint actions`);
    const h = html("tr", {}, html("thead", {}, t));
    for (const c of ["robot", "human", "visits", "mean return"]) html("th", {}, h, c);
    const body = html("tbody", {}, t);
    for (const e of st.root.slice(0, 6)) {
      const chosen = e.robot === st.robot_action && e.human === st.human_action;
      const tr = html("tr", chosen ? { class: "chosen" } : {}, body);
      for (const v of [e.robot, e.human, String(e.visits), e.mean_return.toFixed(3)]) html("td", {}, tr, v);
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
    const colors = ["#d9534f", "#2f6fb5"];
    TRIALS.forEach((trial, i) => {
      const pts = [];
      for (let k = 0; k <= trial.steps.length; k++) pts.push(`${x(k)},${y(stateAt(trial, k).human.tiredness)}`);
      svg("polyline", { points: pts.join(" "), fill: "none", stroke: colors[i % 2], "stroke-width": 2,
        "stroke-dasharray": i ? "5 3" : "" }, chart);
      if (TRIALS.length > 1) {
        const key = html("span", { class: "key" }, document.getElementById("legend"), "ABCD"[i] + ": " + trial.header.allocator.label);
        key.style.color = colors[i % 2];
        key.classList.add(i ? "dashed" : "solid");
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
