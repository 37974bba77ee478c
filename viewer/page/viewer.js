// armrobot replay report: the model in 3-D and the plots of one run, on one time cursor.
// The data (models, runs) is embedded by armrobot.viewer.report; plotly.js draws everything.
(function () {
  "use strict";
  const data = JSON.parse(document.getElementById("armrobot-data").textContent);
  const COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
                   "#7f7f7f", "#d62728"];
  const CONFIG = {displaylogo: false, responsive: true};
  const el = (id) => document.getElementById(id);
  const state = {run: null, frames: null, time: 0, span: [0, 0], playing: false, speed: 1, last: null,
                 ticks: 0, traces: 0, panels: []};

  function bytes(text) {
    const raw = atob(text);
    const out = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
    return out.buffer;
  }
  const floats = (text) => new Float32Array(bytes(text));

  // -- the 3-D view ----------------------------------------------------------------------
  function decodeFrames(run) {
    const f = run.frames;
    const ints = new Int16Array(bytes(f.points));
    const points = ints.length / 3 / f.count;
    const frames = [];
    for (let k = 0; k < f.count; k++) {
      const xyz = [[], [], []];
      for (let p = 0; p < points; p++) {
        const o = 3 * (k * points + p);
        for (let a = 0; a < 3; a++) xyz[a].push(ints[o + a] * f.scale);
      }
      frames.push(xyz);
    }
    return {start: f.start, step: f.step, count: f.count, frames: frames};
  }

  // WebGL lines far from the origin lose precision (their segments break up): the scene is drawn
  // about its own centre, and the axes are labelled in the model's coordinates
  function shift(xyz, centre) { return xyz.map((c, a) => c.map((v) => v - centre[a])); }

  function ticks(range, centre) {
    const span = range[1] - range[0];
    const raw = span / 5, power = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((m) => m * power).find((s) => s >= raw);
    const values = [], text = [];
    for (let v = Math.ceil(range[0] / step) * step; v <= range[1] + 1e-12; v += step) {
      values.push(v - centre);
      text.push(Math.abs(v) < step / 1e6 ? "0" : v.toFixed(Math.max(0, -Math.floor(Math.log10(step)))));
    }
    return {range: [range[0] - centre, range[1] - centre], tickvals: values, ticktext: text};
  }

  function groupsOf(model) {
    // [first point, count] of every polyline, then every marker
    const out = [];
    let at = 0;
    for (const p of model.polylines) { out.push([at, p.points]); at += p.points; }
    for (const m of model.markers) { out.push([at, 1]); at += 1; }
    return out;
  }

  function bounds(frames, paths) {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    const take = (xyz) => { for (let a = 0; a < 3; a++) for (const v of xyz[a]) {
      if (v < lo[a]) lo[a] = v; if (v > hi[a]) hi[a] = v; } };
    frames.forEach(take);
    paths.forEach((p) => take(p.xyz));
    const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.05);
    return [0, 1, 2].map((a) => [lo[a] - 0.08 * size, hi[a] + 0.08 * size]);
  }

  function pathPoints(path) {
    const v = floats(path.points);
    const xyz = [[], [], []];
    for (let i = 0; i < v.length; i += 3) for (let a = 0; a < 3; a++) xyz[a].push(v[i + a]);
    return xyz;
  }

  const MARKER_STYLE = {
    loop: {symbol: "circle-open", size: 5, color: "crimson"},
    weld: {symbol: "diamond-open", size: 5, color: "#d95f02"},
    hand: {symbol: "diamond", size: 5, color: "darkgreen"},
  };

  function drawScene(run) {
    const div = el("view3d");
    Plotly.purge(div);  // a new run may bring another model: start the scene afresh
    div.textContent = "";
    if (!run.model) {
      div.textContent = "no model to draw for this run";
      state.frames = null;
      return;
    }
    const model = data.models[run.model];
    const frames = decodeFrames(run);
    const groups = groupsOf(model);
    const paths = run.paths.map((p) => ({name: p.name, kind: p.kind, xyz: pathPoints(p)}));
    const box = bounds(frames.frames, paths);
    const centre = box.map((r) => 0.5 * (r[0] + r[1]));
    frames.frames = frames.frames.map((xyz) => shift(xyz, centre));
    paths.forEach((p) => { p.xyz = shift(p.xyz, centre); });
    const first = frames.frames[0];
    const slice = (xyz, [at, n]) => xyz.map((c) => c.slice(at, at + n));
    const traces = [];
    model.polylines.forEach((p, i) => {
      const [x, y, z] = slice(first, groups[i]);
      traces.push({type: "scatter3d", mode: "lines+markers", name: p.body, x: x, y: y, z: z, hoverinfo: "name",
                   line: {width: 7, color: COLOURS[i % COLOURS.length]},
                   marker: {size: 2.5, color: "#333"}, showlegend: false});
    });
    model.markers.forEach((m, j) => {
      const [x, y, z] = slice(first, groups[model.polylines.length + j]);
      traces.push({type: "scatter3d", mode: "markers", name: m.name, x: x, y: y, z: z, hoverinfo: "name",
                   marker: MARKER_STYLE[m.kind] || MARKER_STYLE.loop, showlegend: false});
    });
    const moving = traces.length;
    for (const p of paths) {
      traces.push({type: "scatter3d", mode: "lines", name: p.name, x: p.xyz[0], y: p.xyz[1], z: p.xyz[2],
                   hoverinfo: "name", showlegend: true,
                   line: {width: 3, color: p.kind === "recorded" ? "#555" : "#2ca02c",
                          dash: p.kind === "recorded" ? "solid" : "dash"}});
    }
    const axis = (title, a) => Object.assign({title: {text: title}, autorange: false, zeroline: false},
                                             ticks(box[a], centre[a]));
    const layout = {
      margin: {l: 0, r: 0, t: 30, b: 0}, uirevision: "keep",
      title: {text: `${model.name} (${model.side})`, font: {size: 13}},
      legend: {x: 0, y: 0, font: {size: 10}},
      scene: {aspectmode: "manual",
              aspectratio: {x: 1, y: (box[1][1] - box[1][0]) / (box[0][1] - box[0][0]),
                            z: (box[2][1] - box[2][0]) / (box[0][1] - box[0][0])},
              xaxis: axis("x right (m)", 0), yaxis: axis("y forward (m)", 1), zaxis: axis("z up (m)", 2),
              camera: {eye: {x: 0.5, y: -1.5, z: 1.1}, up: {x: 0, y: 0, z: 1}}},
    };
    Plotly.newPlot(div, traces, layout, CONFIG);
    state.frames = frames;
    state.groups = groups;
    state.traces = moving;
  }

  function pose(k) {
    const f = state.frames;
    if (!f) return;
    const xyz = f.frames[Math.max(0, Math.min(f.count - 1, k))];
    const x = [], y = [], z = [], ids = [];
    state.groups.forEach(([at, n], i) => {
      x.push(xyz[0].slice(at, at + n)); y.push(xyz[1].slice(at, at + n)); z.push(xyz[2].slice(at, at + n));
      ids.push(i);
    });
    Plotly.restyle(el("view3d"), {x: x, y: y, z: z}, ids);
  }

  // -- the plots ---------------------------------------------------------------------------
  const DASH = {recorded: "solid", simulated: "dash", residual: "solid", component: "solid"};
  const WIDTH = {recorded: 2.2, simulated: 1.8, residual: 1.4, component: 1.4};

  function drawPlots(run) {
    const holder = el("plots");
    state.panels.forEach((div) => Plotly.purge(div));
    holder.textContent = "";
    state.panels = [];
    const times = run.times.map(floats);
    run.panels.forEach((panel) => {
      const div = document.createElement("div");
      div.className = "panel";
      holder.appendChild(div);
      const colourOf = {};
      const traces = panel.lines.map((line) => {
        const base = line.name.split(",")[0];
        if (!(base in colourOf)) colourOf[base] = COLOURS[Object.keys(colourOf).length % COLOURS.length];
        return {type: "scatter", mode: "lines", name: line.name, x: times[line.time], y: floats(line.values),
                line: {color: colourOf[base], dash: DASH[line.kind] || "solid", width: WIDTH[line.kind] || 1.5}};
      });
      const layout = {
        title: {text: panel.title, font: {size: 12}, x: 0.02, xanchor: "left"},
        margin: {l: 60, r: 10, t: 28, b: 32}, uirevision: "keep",
        xaxis: {title: {text: "time (s)", standoff: 2}, range: state.span.slice()},
        yaxis: {title: {text: panel.unit}},
        legend: {font: {size: 10}, orientation: "h", y: 1.02, yanchor: "bottom", x: 1, xanchor: "right"},
        shapes: [cursor(state.time)],
      };
      Plotly.newPlot(div, traces, layout, CONFIG);
      div.on("plotly_click", (event) => { if (event.points.length) setTime(event.points[0].x); });
      state.panels.push(div);
    });
  }

  function cursor(t) {
    return {type: "line", xref: "x", yref: "paper", x0: t, x1: t, y0: 0, y1: 1, line: {color: "#d62728", width: 1.2}};
  }

  // -- the time cursor ---------------------------------------------------------------------
  function setTime(t) {
    const [t0, t1] = state.span;
    state.time = Math.max(t0, Math.min(t1, Number(t)));
    const f = state.frames;
    if (f && f.count > 1) pose(Math.round((state.time - f.start) / f.step));
    state.panels.forEach((div) => Plotly.relayout(div, {"shapes[0].x0": state.time, "shapes[0].x1": state.time}));
    if (state.ticks > 0) el("slider").value = String(Math.round((state.time - t0) / (t1 - t0) * state.ticks));
    el("clock").textContent = `t = ${state.time.toFixed(3)} s`;
  }

  function tick(now) {
    if (!state.playing) return;
    if (state.last !== null) {
      const [t0, t1] = state.span;
      let t = state.time + (now - state.last) / 1000 * state.speed;
      if (t > t1) t = t0 + (t - t1) % Math.max(t1 - t0, 1e-9);  // play on from the start
      setTime(t);
    }
    state.last = now;
    requestAnimationFrame(tick);
  }

  function play(on) {
    state.playing = on && state.ticks > 0;
    el("play").textContent = state.playing ? "pause" : "play";
    state.last = null;
    if (state.playing) requestAnimationFrame(tick);
  }

  function showRun(k) {
    play(false);
    const run = data.runs[k];
    const g = data.groups.findIndex((group) => group.runs.includes(k));
    if (String(g) !== el("group").value) { el("group").value = String(g); fillRuns(g); }
    el("run").value = String(k);
    state.run = k;
    state.span = run.span;
    state.time = run.span[0];
    el("notes").textContent = run.notes.join(" · ");
    drawScene(run);
    drawPlots(run);
    const f = state.frames;
    const [t0, t1] = run.span;
    state.ticks = t1 > t0 ? (f && f.count > 1 ? Math.round((t1 - t0) / f.step) : 1000) : 0;
    const slider = el("slider");
    slider.max = String(state.ticks);
    slider.disabled = state.ticks === 0;
    el("play").disabled = state.ticks === 0;
    setTime(t0);
  }

  // -- choosing a run ----------------------------------------------------------------------
  function fillRuns(g) {
    const select = el("run");
    select.textContent = "";
    for (const k of data.groups[g].runs) {
      const option = document.createElement("option");
      option.value = String(k);
      option.textContent = data.runs[k].label;
      select.appendChild(option);
    }
  }

  function start() {
    el("title").textContent = data.title;
    el("subtitle").textContent = data.subtitle;
    const groups = el("group");
    data.groups.forEach((g, i) => {
      const option = document.createElement("option");
      option.value = String(i);
      option.textContent = `${g.name || "runs"} (${g.runs.length})`;
      groups.appendChild(option);
    });
    groups.disabled = data.groups.length < 2;
    groups.addEventListener("change", () => { fillRuns(Number(groups.value)); showRun(Number(el("run").value)); });
    el("run").addEventListener("change", () => showRun(Number(el("run").value)));
    el("slider").addEventListener("input", (event) => {
      const [t0, t1] = state.span;
      setTime(t0 + (t1 - t0) * Number(event.target.value) / state.ticks);
    });
    el("play").addEventListener("click", () => play(!state.playing));
    el("speed").addEventListener("change", (event) => { state.speed = Number(event.target.value); });
    fillRuns(0);
    showRun(data.groups[0].runs[0]);
  }

  // for scripted use (and the browser tests): the state and the cursor
  window.armrobotReport = {setTime: setTime, play: play, showRun: showRun, state: state, data: data};
  start();
})();
