// The monitor page: takes the controller's states from /stream and draws them. Read-only.
// The state's shape is documented in monitor/snapshot.py (and the README).

const STALE_MS = 1000;
const RECONNECT_MS = 500;
const PLOT_SECONDS = 60;
const PLOT_POINTS = 3000; // bounded history for the plot
const TRACE_POINTS = 2000; // bounded live TCP trace
const COLOURS = ['#1565c0', '#c62828', '#2e7d32', '#ef6c00', '#6a1b9a', '#00838f', '#5d4037'];

let state = {};
let lastUpdate = -Infinity; // performance.now() of the last state received
let updates = 0;
let drawPending = false;
let jointRows = '';
const history = []; // {t, joints}
let trace = []; // TCP [mm] of this session, seeded by the controller's trace
let view = { azimuth: -0.9, elevation: 0.45, radius: 0 };

const $ = (id) => document.getElementById(id);
const fixed = (v, digits) => (v === null || v === undefined ? '-' : Number(v).toFixed(digits));

function connect() {
  const scheme = location.protocol === 'https:' ? 'wss:' : 'ws:';
  const ws = new WebSocket(`${scheme}//${location.host}/stream`);
  ws.onmessage = (event) => take(JSON.parse(event.data));
  ws.onclose = () => setTimeout(connect, RECONNECT_MS);
}

function take(message) {
  if (message.session !== state.session) { // a controller (re)started: its own history
    state = {};
    history.length = 0;
    trace = [];
    jointRows = '';
  }
  Object.assign(state, message);
  if (message.trace_mm) trace = message.trace_mm.slice(-TRACE_POINTS);
  else if (state.tcp_mm) {
    trace.push(state.tcp_mm);
    if (trace.length > TRACE_POINTS) trace.splice(0, trace.length - TRACE_POINTS);
  }
  if (state.joints_deg) {
    history.push({ t: state.time, joints: state.joints_deg });
    while (history.length > PLOT_POINTS || (history.length && state.time - history[0].t > PLOT_SECONDS)) history.shift();
  }
  lastUpdate = performance.now();
  updates += 1;
  if (!drawPending) { drawPending = true; requestAnimationFrame(render); }
}

function render() {
  drawPending = false;
  document.body.dataset.updates = String(updates);
  $('robot').textContent = state.robot_name || state.robot || 'no robot';
  $('output').textContent = state.output_text || state.output || '';
  const activity = $('activity');
  activity.textContent = state.activity || '-';
  activity.className = `activity ${state.activity || ''}`;
  renderJoints();
  renderTcp();
  renderProgram();
  renderTouches();
  renderMessages();
  drawScene();
  drawPlot();
  drawSeamPlot();
  tickClock();
}

function renderJoints() {
  const names = state.joint_names || [];
  const key = names.join(',');
  const body = document.querySelector('#joints tbody');
  if (key !== jointRows) {
    jointRows = key;
    body.replaceChildren(...names.map((name, i) => {
      const row = document.createElement('tr');
      row.innerHTML = `<th></th><td id="joint-${i}"></td><td class="measured" id="measured-${i}"></td>` +
        `<td><div class="bar" id="bar-${i}"><div></div><div class="reading"></div></div>` +
        `<span class="range" id="range-${i}"></span></td><td id="speed-${i}"></td>`;
      row.querySelector('th').textContent = name;
      return row;
    }));
  }
  // The commanded joints, and beside them those the output reads back (/joint_states, ...)
  const readings = state.readings || null;
  $('joints').classList.toggle('has-readings', readings !== null);
  $('joints-value').textContent = state.joints_source === 'commanded' ? 'commanded' : 'deg';
  $('readings').textContent = readings === null ? '' :
    `measured: ${readings.source}, ${fixed(readings.age_ms, 0)} ms ago, largest difference ` +
    `${fixed(readings.difference_deg, 3)} deg; TCP ${(readings.tcp_mm || []).map((v) => fixed(v, 1)).join(', ')} mm`;
  const shareOf = (value, lo, hi) => Math.min(Math.max((value - lo) / (hi - lo), 0), 1);
  (state.joints_deg || []).forEach((value, i) => {
    const [lo, hi] = (state.limits_deg || [])[i] || [-180, 180];
    const share = shareOf(value, lo, hi);
    $(`joint-${i}`).textContent = fixed(value, 3);
    const measured = readings === null ? null : readings.joints_deg[i];
    $(`measured-${i}`).textContent = fixed(measured, 3);
    const bar = $(`bar-${i}`);
    bar.lastChild.style.display = measured === null ? 'none' : '';
    if (measured !== null) bar.lastChild.style.left = `${(shareOf(measured, lo, hi) * 100).toFixed(1)}%`;
    bar.firstChild.style.left = `${(share * 100).toFixed(1)}%`;
    bar.classList.toggle('near', share < 0.02 || share > 0.98);
    bar.title = `${fixed(lo, 1)} .. ${fixed(hi, 1)} deg`;
    $(`range-${i}`).textContent = ` ${fixed(lo, 0)}..${fixed(hi, 0)}`;
    $(`speed-${i}`).textContent = fixed((state.speeds_deg_s || [])[i], 1);
  });
}

function renderTcp() {
  const xyz = state.tcp_mm || [];
  const rpy = state.tcp_rpy_deg || [];
  ['x', 'y', 'z'].forEach((axis, i) => { $(`tcp-${axis}`).textContent = fixed(xyz[i], 3); });
  ['roll', 'pitch', 'yaw'].forEach((axis, i) => { $(`tcp-${axis}`).textContent = fixed(rpy[i], 3); });
}

function renderProgram() {
  const program = state.program || {};
  $('program').textContent = program.name || 'no program';
  $('line').textContent = program.line || '';
  const progress = program.progress;
  $('progress-bar').style.width = progress === null || progress === undefined ? '0' : `${(progress * 100).toFixed(1)}%`;
  $('progress-text').textContent = progress === null || progress === undefined ? '' : `${(progress * 100).toFixed(1)} %`;
}

function renderTouches() { // the run's searches: where each touched (world mm), its offset
  const rows = (state.touches || []).map((t) => {
    const row = document.createElement('tr');
    for (const text of [t.name, ...t.found_mm.map((v) => fixed(v, 3)), fixed(t.offset_mm, 3)]) {
      const cell = document.createElement('td');
      cell.textContent = text;
      row.appendChild(cell);
    }
    return row;
  });
  $('touches').tBodies[0].replaceChildren(...rows);
}

function renderMessages() {
  const list = $('messages');
  const messages = state.messages || [];
  list.replaceChildren(...messages.slice().reverse().map((m) => {
    const item = document.createElement('li');
    item.className = m.level;
    item.textContent = `${new Date(m.time * 1000).toLocaleTimeString()}  ${m.level.toUpperCase()}  ${m.text}`;
    return item;
  }));
}

function tickClock() {
  const since = state.activity_since;
  $('activity-time').textContent = since ? `for ${formatSeconds(Date.now() / 1000 - since)}` : '';
  const age = performance.now() - lastUpdate;
  const link = $('link');
  const stale = age > STALE_MS;
  link.textContent = stale ? (Number.isFinite(age) ? `stale: no update for ${(age / 1000).toFixed(1)} s` : 'stale: no data yet') : 'live';
  link.classList.toggle('stale', stale);
}

function formatSeconds(s) {
  s = Math.max(0, Math.floor(s));
  return s < 60 ? `${s} s` : `${Math.floor(s / 60)} min ${s % 60} s`;
}

// ------------------------------------------------------------ 3D view (projected on a 2D canvas)
function project(point, canvas) {
  const [x, y, z] = point;
  const ca = Math.cos(view.azimuth), sa = Math.sin(view.azimuth);
  const ce = Math.cos(view.elevation), se = Math.sin(view.elevation);
  const u = ca * y - sa * x; // screen right
  const depth = ca * x + sa * y;
  const v = z * ce - depth * se; // screen up
  const scale = (Math.min(canvas.width, canvas.height) * 0.62) / (view.radius || 1);
  return [canvas.width / 2 + u * scale, canvas.height * 0.78 - v * scale];
}

function polyline(ctx, canvas, points, colour, width, dash = []) {
  if (!points || points.length < 2) return;
  ctx.beginPath();
  ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.setLineDash(dash);
  points.forEach((p, i) => { const [sx, sy] = project(p, canvas); if (i) ctx.lineTo(sx, sy); else ctx.moveTo(sx, sy); });
  ctx.stroke();
  ctx.setLineDash([]);
}

function drawScene() {
  const canvas = $('scene');
  const ctx = canvas.getContext('2d');
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const links = state.links_mm;
  if (!links) return;
  for (const p of links) view.radius = Math.max(view.radius, Math.hypot(p[0], p[1], p[2] * 0.6));
  const r = view.radius;
  for (let k = -4; k <= 4; k++) { // the floor, z = 0
    polyline(ctx, canvas, [[k * r / 4, -r, 0], [k * r / 4, r, 0]], '#e0e0e0', 1);
    polyline(ctx, canvas, [[-r, k * r / 4, 0], [r, k * r / 4, 0]], '#e0e0e0', 1);
  }
  polyline(ctx, canvas, [[0, 0, 0], [r / 4, 0, 0]], '#c62828', 2);
  polyline(ctx, canvas, [[0, 0, 0], [0, r / 4, 0]], '#2e7d32', 2);
  polyline(ctx, canvas, [[0, 0, 0], [0, 0, r / 4]], '#1565c0', 2);
  polyline(ctx, canvas, state.path_mm, '#90a4ae', 2, [6, 4]);
  polyline(ctx, canvas, trace, '#ef6c00', 2);
  polyline(ctx, canvas, links, '#37474f', 9);
  polyline(ctx, canvas, links, '#ffb300', 5);
  ctx.fillStyle = '#263238';
  for (const p of links) { const [sx, sy] = project(p, canvas); ctx.beginPath(); ctx.arc(sx, sy, 5, 0, 2 * Math.PI); ctx.fill(); }
  const [tx, ty] = project(links[links.length - 1], canvas);
  ctx.fillStyle = '#c62828'; ctx.beginPath(); ctx.arc(tx, ty, 6, 0, 2 * Math.PI); ctx.fill();
}

function enableDrag(canvas) {
  let last = null;
  canvas.addEventListener('pointerdown', (e) => { last = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { last = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!last) return;
    view.azimuth -= (e.clientX - last[0]) * 0.01;
    view.elevation = Math.min(1.5, Math.max(-0.2, view.elevation + (e.clientY - last[1]) * 0.01));
    last = [e.clientX, e.clientY];
    drawScene();
  });
}

// ------------------------------------------------------------ joint plots, the last minute
function drawPlot() {
  const canvas = $('plot');
  const ctx = canvas.getContext('2d');
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  if (history.length < 2) return;
  const tEnd = history[history.length - 1].t;
  let lo = Infinity, hi = -Infinity;
  for (const h of history) for (const v of h.joints) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (hi - lo < 1) { lo -= 0.5; hi += 0.5; }
  const left = 44, w = canvas.width - left - 8, h = canvas.height - 24;
  const x = (t) => left + w * (1 - (tEnd - t) / PLOT_SECONDS);
  const y = (v) => 6 + h * (1 - (v - lo) / (hi - lo));
  ctx.fillStyle = '#555'; ctx.font = '11px sans-serif';
  ctx.fillText(`${hi.toFixed(0)}°`, 2, 12); ctx.fillText(`${lo.toFixed(0)}°`, 2, h + 6);
  ctx.fillText('-60 s', left, canvas.height - 4); ctx.fillText('now', canvas.width - 30, canvas.height - 4);
  const n = history[history.length - 1].joints.length;
  for (let j = 0; j < n; j++) {
    ctx.beginPath(); ctx.strokeStyle = COLOURS[j % COLOURS.length]; ctx.lineWidth = 1.5;
    history.forEach((p, i) => { if (i) ctx.lineTo(x(p.t), y(p.joints[j])); else ctx.moveTo(x(p.t), y(p.joints[j])); });
    ctx.stroke();
    ctx.fillStyle = COLOURS[j % COLOURS.length];
    ctx.fillText((state.joint_names || [])[j] || `J${j + 1}`, left + 6 + j * 44, canvas.height - 4 - 12);
  }
}

// ------------------------------------------------------------ the seam sensor's offset
// state.seam_offsets (monitor/readings.py SeamOffsets): per reading t_s, lateral_mm,
// height_mm (null: the seam lost there). window.__seamPlot holds what was last drawn.
function drawSeamPlot() {
  const seam = state.seam_offsets || null;
  $('seam-panel').hidden = seam === null;
  window.__seamPlot = seam === null ? null :
    { t_s: seam.t_s, lateral_mm: seam.lateral_mm, height_mm: seam.height_mm };
  if (seam === null) return;
  const canvas = $('seam-plot');
  const ctx = canvas.getContext('2d');
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const n = seam.t_s.length;
  const found = seam.lateral_mm.filter((v) => v !== null).length;
  const last = n ? seam.lateral_mm[n - 1] : null;
  $('seam-text').textContent = `${seam.count} readings, ${n - found} of the last ${n} lost; ` +
    (last === null ? 'now: lost' : `now: lateral ${fixed(last, 2)} mm, height ${fixed(seam.height_mm[n - 1], 2)} mm`);
  if (n < 2) return;
  const t0 = seam.t_s[0], t1 = Math.max(seam.t_s[n - 1], t0 + 1e-3);
  let lo = -1, hi = 1;
  for (const series of [seam.lateral_mm, seam.height_mm]) {
    for (const v of series) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  }
  const left = 44, w = canvas.width - left - 8, h = canvas.height - 30;
  const x = (t) => left + w * (t - t0) / (t1 - t0);
  const y = (v) => 6 + h * (1 - (v - lo) / (hi - lo));
  ctx.fillStyle = '#555'; ctx.font = '11px sans-serif';
  ctx.fillText(`${hi.toFixed(1)} mm`, 2, 12); ctx.fillText(`${lo.toFixed(1)} mm`, 2, h + 6);
  ctx.fillText(`${t0.toFixed(1)} s`, left, canvas.height - 4);
  ctx.fillText(`${t1.toFixed(1)} s`, canvas.width - 44, canvas.height - 4);
  ctx.strokeStyle = '#bdbdbd'; ctx.beginPath(); ctx.moveTo(left, y(0)); ctx.lineTo(left + w, y(0)); ctx.stroke();
  [['lateral', seam.lateral_mm, COLOURS[0]], ['height', seam.height_mm, COLOURS[1]]].forEach(([name, series, colour], k) => {
    ctx.beginPath(); ctx.strokeStyle = colour; ctx.lineWidth = 1.5;
    let pen = false; // a lost reading breaks the line
    series.forEach((v, i) => {
      if (v === null) { pen = false; return; }
      if (pen) ctx.lineTo(x(seam.t_s[i]), y(v)); else ctx.moveTo(x(seam.t_s[i]), y(v));
      pen = true;
    });
    ctx.stroke();
    ctx.fillStyle = colour; ctx.fillText(name, left + 60 + k * 60, canvas.height - 4);
  });
}

enableDrag($('scene'));
setInterval(tickClock, 200);
connect();
