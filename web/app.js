// sketch2mocap sketch pad: draw a stick figure stroke by stroke (spine, head, arms, legs),
// see the matching clips after every stroke, play one from its matched camera, mark
// ranges, put them on a timeline, blend them and download the BVH. Talks to the JSON
// API of `sketch2mocap serve` (docs/api.md).
'use strict';

const $ = (id) => document.getElementById(id);
const W = 800, H = 600;  // the query's canvas units, y down
const TOP = 12;          // matches asked for per key pose unless the page's "show" asks for more
// Places 2 to 4 of a one-pose query go to actions not yet shown (engine/rank/consensus.h).
const VARY_ACTIONS = 4;
const resultCount = () => Number(document.getElementById('result-count')?.value) || TOP;
const FPS = 30;          // timeline and blend frames per second
const TRANSITION = 0.4;  // seconds of overlap between a new range and the previous one

// The method's drawing order (section 3.3); each slot is one stroke.
const SLOTS = [
  { part: 'spine', label: 'spine', color: '#374151',
    hint: 'Draw the <b>spine</b>: one stroke from the pelvis up to the base of the neck.' },
  { part: 'head', label: 'head', color: '#7c3aed',
    hint: 'Draw the <b>head</b>: a small circle above the spine, or a line from the neck to the top of the head.' },
  { part: 'arm', label: 'arm', color: '#2563eb',
    hint: 'Draw an <b>arm</b> from the shoulder to the hand; bend the stroke where the elbow is.' },
  { part: 'arm', label: 'arm', color: '#2563eb', hint: 'Draw the other <b>arm</b>, shoulder to hand.' },
  { part: 'leg', label: 'leg', color: '#059669',
    hint: 'Draw a <b>leg</b> from the hip to the foot; bend the stroke where the knee is.' },
  { part: 'leg', label: 'leg', color: '#059669', hint: 'Draw the other <b>leg</b>, hip to foot.' },
];
const CURVE_COLOR = '#db2777';
const MATCH_COLOR = '#f97316';
// The slot of each part the engine reads a stroke as (its answer's "strokes"), and the
// colour of a stroke drawn in any order that it has not read yet.
const SLOT_OF_PART = { spine: 0, head: 1, left_arm: 2, right_arm: 3, left_leg: 4, right_leg: 5 };
const UNREAD_COLOR = '#a8a29e';
// The player's figure in the renderer's colours (viewer/render.cc side_colour): left limbs
// blue, right limbs red, the middle grey.
const SIDE_COLOR = { left: '#2d78cd', right: '#d74632', middle: '#645f5f' };
// Requests the server takes (GET /api/database "limits", app/server_api.h); replaced by
// the database's own.
let LIMITS = { stroke_points: 5000, points: 20000 };

// The standard skeleton's parents (core/skeleton.h); replaced by /api/skeleton.
let PARENTS = [-1, 0, 0, 0, 3, 4, 1, 2, 6, 7, 5, 10, 11, 5, 5, 13, 14, 15, 16, 17, 18];
let JOINT = {};  // name -> index
let JOINT_NAMES = [];  // index -> name
const HEAD = 12, UPPER_NECK = 11;

const state = {
  features: { curves: false, multi_pose: 'separate' },
  poses: [newPose()],
  active: 0,
  tool: 'pose',
  nextSlot: null,   // slot the user picked, else the first free one
  drawing: null,    // the stroke being drawn
  hover: null,      // result under the mouse: its pose is drawn over the sketch
  selected: null,   // {clip, snapshot}
  querySeq: 0,
  answered: 0,
  combined: null,   // {results, sent, curves}: the ranking of a multi-pose or curve query
  timeline: [],     // {clip, start, end, at, yaw, pitch}
  blendBvh: null,
};

function newPose() { return { items: [], time: null, answer: null, error: null }; }
const pose = () => state.poses[state.active];
const strokesOf = (p) => p.items.filter((it) => it.kind === 'stroke');
const curvesOf = (p) => p.items.filter((it) => it.kind === 'curve');
// The ground line (engine/rank/ground.h): at most one per pose, its drag's two ends.
const groundOf = (p) => p.items.find((it) => it.kind === 'ground');
const GROUND_COLOR = '#78716c';
const hasSpine = (p) => strokesOf(p).some((s) => s.slot === 0);
// "Any order": the engine reads each stroke's part from the figure. Until it has read a
// stroke (unread), the stroke's slot is only a place holder and it is drawn in UNREAD_COLOR;
// once read, its slot, colour, label and the hint are those of the part read.
const freeOrder = () => $('free-order').checked;
const strokeColor = (s) => (s.unread && freeOrder() ? UNREAD_COLOR : SLOTS[s.slot].color);

function freeSlot(p) {
  const used = new Set(strokesOf(p).map((s) => s.slot));
  if (state.nextSlot !== null && !used.has(state.nextSlot) && !freeOrder()) return state.nextSlot;
  for (let i = 0; i < SLOTS.length; ++i) if (!used.has(i)) return i;
  return -1;
}

// ---- API -------------------------------------------------------------------------

async function api(path, options = {}) {
  const res = await fetch(path, options);
  const type = res.headers.get('content-type') || '';
  const body = type.includes('json') ? await res.json() : await res.text();
  if (!res.ok) throw new Error(body && body.error ? body.error : `${res.status} ${res.statusText}`);
  return body;
}
const postJson = (path, body, signal) =>
  api(path, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body), signal });

// ---- geometry --------------------------------------------------------------------

function cameraAxes(yawDeg, pitchDeg) {
  // The one camera, core/camera.h camera_axes (the formula the matcher searches and the
  // server's "joints2d" are projected with), written again here only because the player
  // turns the camera as the user drags: P lands at (ex . P, ey . P), y up. The API
  // speaks degrees; the formula takes radians.
  const y = yawDeg * Math.PI / 180, p = pitchDeg * Math.PI / 180;
  const cy = Math.cos(y), sy = Math.sin(y), cp = Math.cos(p), sp = Math.sin(p);
  return { ex: [cy, 0, sy], ey: [sp * sy, cp, -sp * cy] };
}

function canvasPoint(canvas, ev) {
  const r = canvas.getBoundingClientRect();
  return [(ev.clientX - r.left) * (W / r.width), (ev.clientY - r.top) * (H / r.height)];
}

function setupCanvas(canvas, w, h) {
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(w * dpr);
  canvas.height = Math.round(h * dpr);
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return ctx;
}

function polyline(ctx, pts) {
  ctx.beginPath();
  pts.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
  ctx.stroke();
}

// The side of a joint by its name, as the renderer tells them (viewer/render.cc side_of).
const sideOf = (name) => (name && name.startsWith('left_') ? 'left' : name && name.startsWith('right_') ? 'right' : 'middle');

// A figure of 2D joints (canvas units): bones to parents, a head circle, joint dots. With
// `sides`, each bone and dot in the colour of its joint's side (SIDE_COLOR; `names` give
// the sides, the standard joints' by default), else all in `color`.
function drawFigure(ctx, joints, { color = MATCH_COLOR, width = 3, alpha = 1, dots = true, sides = false,
  parents = PARENTS, names = JOINT_NAMES } = {}) {
  const colorOf = (j) => (sides ? SIDE_COLOR[sideOf(names[j])] : color);
  ctx.save();
  ctx.globalAlpha = alpha;
  ctx.strokeStyle = color;
  ctx.fillStyle = color;
  ctx.lineWidth = width;
  ctx.lineCap = 'round';
  ctx.lineJoin = 'round';
  const standard = parents === PARENTS;
  for (let j = 1; j < joints.length; ++j) {
    const p = parents[j];
    if (p < 0 || !joints[j] || !joints[p]) continue;
    if (standard && j === HEAD) continue;
    ctx.strokeStyle = colorOf(j);
    polyline(ctx, [joints[p], joints[j]]);
  }
  if (standard && joints[HEAD] && joints[UPPER_NECK]) {
    const [hx, hy] = joints[HEAD], [nx, ny] = joints[UPPER_NECK];
    const r = Math.hypot(hx - nx, hy - ny) / 2;
    ctx.strokeStyle = colorOf(HEAD);
    ctx.beginPath();
    ctx.arc((hx + nx) / 2, (hy + ny) / 2, Math.max(r, 1), 0, 2 * Math.PI);
    ctx.stroke();
  }
  if (dots) {
    joints.forEach((q, j) => {
      if (!q) return;
      ctx.fillStyle = colorOf(j);
      ctx.beginPath();
      ctx.arc(q[0], q[1], width * 0.9, 0, 2 * Math.PI);
      ctx.fill();
    });
  }
  ctx.restore();
}

function drawArrowHead(ctx, pts, size) {
  if (pts.length < 2) return;
  const [x1, y1] = pts[pts.length - 1];
  let k = pts.length - 2;
  while (k > 0 && Math.hypot(pts[k][0] - x1, pts[k][1] - y1) < size) --k;
  const [x0, y0] = pts[k];
  const a = Math.atan2(y1 - y0, x1 - x0);
  ctx.beginPath();
  ctx.moveTo(x1, y1);
  ctx.lineTo(x1 - size * Math.cos(a - 0.45), y1 - size * Math.sin(a - 0.45));
  ctx.lineTo(x1 - size * Math.cos(a + 0.45), y1 - size * Math.sin(a + 0.45));
  ctx.closePath();
  ctx.fill();
}

function drawStrokes(ctx, p, scale = 1, { grey = false } = {}) {
  ctx.save();
  ctx.lineCap = 'round';
  ctx.lineJoin = 'round';
  for (const it of p.items) {
    const color = grey ? '#9ca3af' : it.kind === 'curve' ? CURVE_COLOR : it.kind === 'ground' ? GROUND_COLOR : strokeColor(it);
    ctx.strokeStyle = color;
    ctx.fillStyle = color;
    ctx.lineWidth = (it.kind === 'curve' ? 2.5 : it.kind === 'ground' ? 3 : 4) * scale;
    ctx.setLineDash(it.kind === 'curve' ? [8 * scale, 6 * scale] : []);
    polyline(ctx, it.kind === 'ground' ? [it.points[0], it.points[it.points.length - 1]] : it.points);
    if (it.kind === 'curve') {
      ctx.setLineDash([]);
      drawArrowHead(ctx, it.points, 12 * scale);
    }
  }
  ctx.restore();
}

// The guide shown on an empty canvas: a faint figure with the drawing order on it.
function drawGuide(ctx) {
  const cx = 400, guide = [
    { slot: 0, pts: [[cx, 340], [cx, 220]], at: [cx + 16, 285] },
    { slot: 1, circle: [cx, 185, 30], at: [cx + 40, 170] },
    { slot: 2, pts: [[cx - 4, 226], [cx - 44, 282], [cx - 70, 330]], at: [cx - 82, 280] },
    { slot: 3, pts: [[cx + 4, 226], [cx + 44, 282], [cx + 70, 330]], at: [cx + 82, 280] },
    { slot: 4, pts: [[cx - 3, 342], [cx - 30, 420], [cx - 44, 500]], at: [cx - 62, 430] },
    { slot: 5, pts: [[cx + 3, 342], [cx + 30, 420], [cx + 44, 500]], at: [cx + 62, 430] },
  ];
  ctx.save();
  ctx.globalAlpha = 0.22;
  ctx.lineWidth = 5;
  ctx.lineCap = 'round';
  ctx.setLineDash([10, 9]);
  for (const g of guide) {
    ctx.strokeStyle = SLOTS[g.slot].color;
    if (g.circle) {
      ctx.beginPath();
      ctx.arc(...g.circle, 0, 2 * Math.PI);
      ctx.stroke();
    } else polyline(ctx, g.pts);
  }
  ctx.globalAlpha = 0.55;
  ctx.setLineDash([]);
  ctx.font = '600 15px system-ui, "DejaVu Sans", sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'middle';
  for (const g of guide) {
    ctx.fillStyle = SLOTS[g.slot].color;
    ctx.beginPath();
    ctx.arc(g.at[0], g.at[1], 11, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillStyle = '#fff';
    ctx.fillText(String(g.slot + 1), g.at[0], g.at[1] + 1);
  }
  ctx.restore();
}

// ---- the sketch canvas -----------------------------------------------------------

const sketchCanvas = $('sketch');
const sketchCtx = setupCanvas(sketchCanvas, W, H);

function renderSketch() {
  const ctx = sketchCtx, p = pose();
  ctx.clearRect(0, 0, W, H);
  ctx.fillStyle = '#e5e7eb';
  for (let x = 25; x < W; x += 50) for (let y = 25; y < H; y += 50) ctx.fillRect(x - 1, y - 1, 2, 2);
  if (p.backdrop) {  // a drawing on paper this pose was read from, faded under its strokes
    ctx.save();
    ctx.globalAlpha = 0.35;
    ctx.drawImage(p.backdrop.image, p.backdrop.x, p.backdrop.y, p.backdrop.w, p.backdrop.h);
    ctx.restore();
  }
  if (p.items.length === 0 && !state.drawing && !p.backdrop) drawGuide(ctx);
  if (state.hover && state.hover.overlay && state.hover.pose === state.active)
    drawFigure(ctx, state.hover.overlay, { alpha: 0.55, width: 4 });
  drawStrokes(ctx, p);
  if (state.drawing) drawStrokes(ctx, { items: [state.drawing] });
  // Drawn in any order: the part the engine read each stroke as, at the stroke's middle.
  if (freeOrder()) {
    ctx.save();
    ctx.font = '12px system-ui, "DejaVu Sans", sans-serif';
    ctx.fillStyle = '#111827';
    for (const s of strokesOf(p)) {
      if (s.unread || !s.points.length) continue;
      const m = s.points[Math.floor(s.points.length / 2)];
      ctx.fillText(s.part.replace('_', ' '), m[0] + 8, m[1] - 6);
    }
    ctx.restore();
  }
  // Where the engine put the joints of the strokes (elbows and knees at the bends).
  if (p.answer && p.answer.sketch) {
    ctx.save();
    ctx.fillStyle = '#fff';
    ctx.strokeStyle = '#111827';
    ctx.lineWidth = 1.5;
    for (const [name, q] of Object.entries(p.answer.sketch)) {
      if (name.endsWith('_dummy')) continue;
      ctx.beginPath();
      ctx.arc(q[0], q[1], 3.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    ctx.restore();
  }
}

function renderParts() {
  // Any order: the parts the engine has read are drawn, the first part not read is next.
  const p = pose(), free = freeOrder(), drawn = strokesOf(p);
  const used = new Set(drawn.filter((s) => !(free && s.unread)).map((s) => s.slot));
  const next = !free ? freeSlot(p) : drawn.length >= SLOTS.length ? -1 : SLOTS.findIndex((_, i) => !used.has(i));
  const locked = (i) => !free && i > 0 && !used.has(0);
  const ol = $('parts');
  ol.replaceChildren(...SLOTS.map((s, i) => {
    const li = document.createElement('li');
    li.style.setProperty('--part', s.color);
    li.dataset.slot = i;
    li.className = used.has(i) ? 'done' : i === next && state.tool === 'pose' ? 'next' : '';
    if (locked(i)) li.classList.add('locked');
    li.innerHTML = `<span class="n">${used.has(i) ? '✓' : i + 1}</span>${s.label}`;
    li.title = used.has(i) ? (free ? 'read from the drawing' : 'drawn (undo to redraw)')
      : locked(i) ? 'draw the spine first' : free ? 'not read from the drawing yet' : 'draw this next';
    li.onclick = () => {
      if (free || used.has(i) || locked(i)) return;
      state.nextSlot = i;
      setTool('pose');
      renderParts();
    };
    return li;
  }));
  const hint = $('hint');
  if (state.tool === 'curve') {
    const j = $('curve-joint'), what = j.value ? `the ${j.options[j.selectedIndex].text}` : 'a joint';
    hint.innerHTML = $('curve-kind').value === 'rotation'
      ? `Draw the <b style="color:${CURVE_COLOR}">arc that ${what}'s bone sweeps</b> as it turns, in the direction it turns.`
      : `Draw the <b style="color:${CURVE_COLOR}">path of ${what}</b> in the direction it moves` +
        (j.value ? '.' : ', ending at the joint (motion lines trail behind the moving part).');
  } else if (next < 0) {
    hint.innerHTML = 'The figure is complete. Undo a stroke to redraw it, or click a match to play it.';
  } else {
    hint.innerHTML = (free ? 'Any order: ' : '') + SLOTS[next].hint;
    hint.style.setProperty('--part', SLOTS[next].color);
  }
  const n = strokesOf(p).length, c = curvesOf(p).length;
  $('stroke-count').textContent = `${n} of 6 strokes` + (c ? `, ${c} curve${c > 1 ? 's' : ''}` : '');
  $('undo').disabled = p.items.length === 0;
  $('clear').disabled = p.items.length === 0;
  $('pose-time').value = p.time === null ? '' : p.time;
}

function renderPoseTabs() {
  const tabs = $('pose-tabs');
  const buttons = state.poses.map((p, i) => {
    const b = document.createElement('button');
    b.className = 'tab' + (i === state.active ? ' active' : '');
    b.textContent = state.poses.length > 1 ? `Key pose ${i + 1}` : 'Key pose';
    b.title = 'Each key pose is one sketch; the query sends them all';
    b.onclick = () => { state.active = i; state.hover = null; renderAll(); };
    return b;
  });
  if (state.poses.length < 2) {
    const add = document.createElement('button');
    add.className = 'tab';
    add.id = 'add-pose';
    add.textContent = '+ key pose';
    add.title = 'A second key-pose canvas, for a multi-sketch query';
    add.onclick = () => { state.poses.push(newPose()); state.active = state.poses.length - 1; renderAll(); };
    buttons.push(add);
  } else {
    const del = document.createElement('button');
    del.className = 'tab';
    del.textContent = '×';
    del.title = 'Remove this key pose';
    del.onclick = () => {
      state.poses.splice(state.active, 1);
      state.active = Math.max(0, state.active - 1);
      renderAll();
      runQuery();
    };
    buttons.push(del);
  }
  tabs.replaceChildren(...buttons);
}

function setTool(tool) {
  state.tool = tool;
  $('tool-pose').classList.toggle('active', tool === 'pose');
  $('tool-curve').classList.toggle('active', tool === 'curve');
  $('tool-ground').classList.toggle('active', tool === 'ground');
  $('curve-joint').hidden = $('curve-kind').hidden = tool !== 'curve';
  renderParts();
}

sketchCanvas.addEventListener('pointerdown', (ev) => {
  if (ev.button !== 0) return;
  const p = pose();
  if (state.tool === 'ground') {
    state.drawing = { kind: 'ground', points: [canvasPoint(sketchCanvas, ev)] };
  } else if (state.tool === 'curve') {
    state.drawing = { kind: 'curve', joint: $('curve-joint').value, curveKind: $('curve-kind').value,
      points: [canvasPoint(sketchCanvas, ev)] };
  } else {
    const slot = freeSlot(p);
    if (slot < 0) return flash('The figure has all six strokes: undo one to redraw it.');
    state.drawing = { kind: 'stroke', slot, part: SLOTS[slot].part, points: [canvasPoint(sketchCanvas, ev)],
      unread: freeOrder() };
  }
  sketchCanvas.setPointerCapture(ev.pointerId);
  renderSketch();
});
sketchCanvas.addEventListener('pointermove', (ev) => {
  if (!state.drawing) return;
  const q = canvasPoint(sketchCanvas, ev), pts = state.drawing.points, last = pts[pts.length - 1];
  if (Math.hypot(q[0] - last[0], q[1] - last[1]) < 2) return;  // thin the stroke: 2 canvas units apart
  pts.push(q);
  renderSketchSoon();
});
// At most once a frame while drawing: a long scribble is thousands of pointer events.
let sketchFrame = 0;
function renderSketchSoon() {
  if (!sketchFrame) sketchFrame = requestAnimationFrame(() => { sketchFrame = 0; renderSketch(); });
}
const endStroke = () => {
  const d = state.drawing;
  if (!d) return;
  state.drawing = null;
  if (d.points.length < 2 || pathLength(d.points) < 8) return renderSketch();  // a click, not a stroke
  d.points = d.points.map(([x, y]) => [Math.round(x * 10) / 10, Math.round(y * 10) / 10]);
  // Spine first: before it is drawn a limb has nothing to attach to.
  if (d.kind === 'stroke' && d.slot !== 0 && !hasSpine(pose())) {
    flash('Draw the spine first.');
    return renderSketch();
  }
  if (d.kind === 'ground') {
    // Its two ends make the line; the engine refuses one closer to vertical than horizontal.
    const [a, b] = [d.points[0], d.points[d.points.length - 1]];
    if (!(Math.abs(b[0] - a[0]) > Math.abs(b[1] - a[1]))) {
      flash('Draw the ground line across, under the feet.');
      return renderSketch();
    }
    d.points = [a, b];
    pose().items = pose().items.filter((it) => it.kind !== 'ground');  // one per pose: the new one replaces it
  }
  pose().items.push(d);
  state.nextSlot = null;
  renderAll();
  runQuery();
};
sketchCanvas.addEventListener('pointerup', endStroke);
sketchCanvas.addEventListener('pointercancel', endStroke);

function pathLength(pts) {
  let l = 0;
  for (let i = 1; i < pts.length; ++i) l += Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]);
  return l;
}

function undo() {
  const p = pose();
  if (!p.items.length) return;
  p.items.pop();
  if (!hasSpine(p)) {
    // Guided: the limbs hang on the spine. Any order: the engine finds the spine among
    // the strokes left; the first holds its place until it is read again.
    const left = strokesOf(p);
    if (freeOrder() && left.length) Object.assign(left[0], { slot: 0, unread: true });
    else p.items = [];
  }
  renderAll();
  runQuery();
}
$('undo').onclick = undo;
// The description filter and the number of matches re-run the query as they change.
let filterTimer = null;
$('text-filter').oninput = () => { clearTimeout(filterTimer); filterTimer = setTimeout(runQuery, 250); };
$('result-count').onchange = () => runQuery();
$('vary-actions').onchange = () => runQuery();
// Into any order, every stroke is read anew; back to the guided order, each keeps the part
// it was read as (its slot), unless it was not read.
$('free-order').onchange = () => {
  for (const p of state.poses) for (const s of strokesOf(p)) s.unread = freeOrder();
  renderAll();
  runQuery();
};
$('clear').onclick = () => { pose().items = []; pose().backdrop = null; state.nextSlot = null; renderAll(); runQuery(); };

// ---- a drawing on paper (POST /api/query-image) --------------------------------------

// The image is sent at most 1000 pixels on its long side (what the server reads it at),
// as PNG, under the request limit; the strokes read come back in its pixels and are put
// on the canvas, fitted and centred, as if drawn in any order.
async function readDrawing(file) {
  const bitmap = await createImageBitmap(file);
  const k = Math.min(1, 1000 / Math.max(bitmap.width, bitmap.height));
  const c = document.createElement('canvas');
  c.width = Math.round(bitmap.width * k);
  c.height = Math.round(bitmap.height * k);
  c.getContext('2d').drawImage(bitmap, 0, 0, c.width, c.height);
  const png = await new Promise((resolve) => c.toBlob(resolve, 'image/png'));
  const params = new URLSearchParams({ top: String(resultCount()) });
  const text = $('text-filter').value.trim();
  if (text) params.set('text', text);
  if ($('vary-actions').checked) params.set('vary_actions', String(VARY_ACTIONS));
  $('query-status').textContent = 'reading the drawing…';
  let answer;
  try {
    answer = await api(`/api/query-image?${params}`, { method: 'POST', headers: { 'Content-Type': 'image/png' }, body: png });
  } catch (e) {
    $('query-status').textContent = '';
    flash(`The drawing could not be read: ${escapeHtml(e.message)}`);
    return;
  }
  const im = answer.image, s = 0.95 * Math.min(W / im.width, H / im.height);
  const ox = (W - s * im.width) / 2, oy = (H - s * im.height) / 2;
  const p = pose();
  p.items = im.strokes.map((st) => ({
    kind: 'stroke', slot: SLOT_OF_PART[st.part], part: st.part,
    points: st.points.map(([x, y]) => [Math.round((ox + s * x) * 10) / 10, Math.round((oy + s * y) * 10) / 10]),
  }));
  p.backdrop = { image: c, x: ox, y: oy, w: s * im.width, h: s * im.height };
  $('free-order').checked = true;
  state.nextSlot = null;
  renderAll();
  runQuery();
}
$('image-file').onchange = (ev) => {
  const file = ev.target.files && ev.target.files[0];
  ev.target.value = '';
  if (file) readDrawing(file);
};
$('tool-pose').onclick = () => setTool('pose');
$('tool-curve').onclick = () => setTool('curve');
$('tool-ground').onclick = () => setTool('ground');
$('curve-joint').onchange = $('curve-kind').onchange = () => renderParts();
$('pose-time').onchange = (ev) => {
  const v = ev.target.value.trim();
  pose().time = v === '' ? null : Math.max(0, Number(v));
  runQuery();
};

let flashTimer = null;
function flash(message) {
  const hint = $('hint');
  hint.innerHTML = `<span class="error">${message}</span>`;
  clearTimeout(flashTimer);
  flashTimer = setTimeout(renderParts, 2200);
}

// ---- querying (after every stroke) -------------------------------------------------

// The query JSON of `sketch2mocap query` (engine/sketch/query.h): strokes with their parts in
// the drawing order, one entry per key pose that has its spine, and the joint curves
// drawn beside each pose ("pose": its index among the poses sent).
// `order[k]`: the stroke items of sent pose k in the order sent (what the answer's
// "strokes" and the server's "strokes[i]" refer to).
function buildQuery() {
  const sent = [], poses = [], curves = [], order = [];
  state.poses.forEach((p, i) => {
    if (!hasSpine(p)) return;
    // Guided: the part of each slot, in slot order. Any order: the strokes as drawn, and the
    // engine reads their parts from the figure (its answer's "strokes" name them).
    const items = freeOrder() ? strokesOf(p) : strokesOf(p).slice().sort((a, b) => a.slot - b.slot);
    const strokes = items.map((s) => (freeOrder() ? { points: s.points } : { part: s.part, points: s.points }));
    const entry = { strokes };
    if (p.time !== null) entry.time = p.time;
    const ground = groundOf(p);
    if (ground) entry.ground = ground.points;
    if (state.features.curves)
      for (const c of curvesOf(p)) {
        const curve = { kind: c.curveKind, pose: poses.length, points: c.points };
        if (c.joint) curve.joint = c.joint;
        curves.push(curve);
      }
    poses.push(entry);
    sent.push(i);
    order.push(items);
  });
  // Every stroke and curve within the server's limits on points (simplifyToLimits).
  const lines = [...poses.flatMap((e) => e.strokes), ...curves];
  simplifyToLimits(lines.map((l) => l.points)).forEach((pts, k) => { lines[k].points = pts; });
  const body = { width: W, height: H, top: resultCount(), poses };
  const text = $('text-filter').value.trim();
  if (text) body.text = text;
  if ($('vary-actions').checked) body.vary_actions = VARY_ACTIONS;
  if (curves.length) body.curves = curves;
  return { sent, body, order };
}

// ---- strokes of too many points ------------------------------------------------------

// The server refuses a stroke or curve of more than LIMITS.stroke_points points, and a
// query of more than LIMITS.points in all (a 413: the limits bound what one request may
// cost, for every client alike). A hand that scribbles long makes that many pointer
// events, most of them on a straight or gently curved line; only the page knows they are
// samples of one drawn line that fewer points can carry, so it is the page that
// simplifies them, before sending, and the server stays strict. Ramer-Douglas-Peucker (as
// OpenCV's approxPolyDP) to SIMPLIFY_TOLERANCE canvas units, a quarter of a pixel of the
// 800 x 600 canvas, so the line sent is the line drawn; and if that still leaves too many
// (a scribble with a turn every pointer event), evenly spaced points of it.
const SIMPLIFY_TOLERANCE = 0.25;

function segmentDistance(q, a, b) {
  const ex = b[0] - a[0], ey = b[1] - a[1], l2 = ex * ex + ey * ey;
  const t = l2 > 0 ? Math.max(0, Math.min(1, ((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / l2)) : 0;
  return Math.hypot(q[0] - a[0] - t * ex, q[1] - a[1] - t * ey);
}

// The points of `pts` that keep every point within `tolerance` of the polyline through them
// (distances to segments, so a stroke that goes back over itself keeps its turning points).
function simplifyPolyline(pts, tolerance = SIMPLIFY_TOLERANCE) {
  const n = pts.length;
  if (n < 3) return pts.slice();
  const keep = new Uint8Array(n);
  keep[0] = keep[n - 1] = 1;
  const stack = [[0, n - 1]];
  while (stack.length) {
    const [a, b] = stack.pop();
    let worst = -1, far = tolerance;
    for (let i = a + 1; i < b; ++i) {
      const d = segmentDistance(pts[i], pts[a], pts[b]);
      if (d > far) { far = d; worst = i; }
    }
    if (worst >= 0) {
      keep[worst] = 1;
      stack.push([a, worst], [worst, b]);
    }
  }
  return pts.filter((_, i) => keep[i]);
}

// `count` points of `pts`, evenly spaced along the list, its two ends among them.
function decimate(pts, count) {
  if (pts.length <= count) return pts.slice();
  count = Math.max(2, count);
  return Array.from({ length: count }, (_, k) => pts[Math.round((k * (pts.length - 1)) / (count - 1))]);
}

// Each line of points within LIMITS.stroke_points, and all of them within LIMITS.points;
// lines within the limits are sent as drawn.
function simplifyToLimits(lines) {
  const each = LIMITS.stroke_points, all = LIMITS.points;
  const total = (ls) => ls.reduce((a, l) => a + l.length, 0);
  let out = lines.map((l) => (l.length > each ? decimate(simplifyPolyline(l), each) : l));
  if (total(out) > all) {
    out = out.map((l) => simplifyPolyline(l));
    const n = total(out);
    if (n > all) out = out.map((l) => decimate(l, Math.floor((l.length * all) / n)));
  }
  return out;
}

// ---- messages in the user's words ------------------------------------------------------

const ordinal = (n) => {
  const t = n % 100, u = n % 10;
  return `${n}${t >= 11 && t <= 13 ? 'th' : u === 1 ? 'st' : u === 2 ? 'nd' : u === 3 ? 'rd' : 'th'}`;
};

// A stroke as the user knows it: its place in the drawing order of its key pose, and in
// the guided order its part ("the 4th stroke (arm)").
function strokeWords(p, s, withPart = true) {
  const n = strokesOf(p).indexOf(s) + 1;
  const part = !withPart || freeOrder() || s.unread ? '' : ` (${SLOTS[s.slot].label})`;
  return n > 0 ? `the ${ordinal(n)} stroke${part}` : 'a stroke';
}
const poseWords = (i) => (state.poses.length > 1 ? `key pose ${i + 1}` : 'the key pose');
const capitalise = (t) => t.charAt(0).toUpperCase() + t.slice(1);

// A stroke, its message, and the message it makes: "the 4th stroke is a second closed
// loop; only the head is drawn closed (the 2nd stroke is the head)".
function strokeSentence(who, why) {
  let m = /^a (second )?closed loop(?:, and|, but) (.+?) is the head: only the head is drawn closed$/.exec(why);
  if (m) return `${who} is a ${m[1] || ''}closed loop; only the head is drawn closed (${m[2]} is the head)`;
  if (/^an? /.test(why)) return `${who} is ${why}`;
  if (/^(cannot|needs|has|must|comes) /.test(why)) return `${who} ${why}`;
  return `${who}: ${why}`;
}

// The server names what it refused as its JSON does, for the command line and every client
// ("query: poses[0].strokes[3]: a second closed loop, and strokes[1] is the head: ...",
// zero-based); the page says it with the strokes the user drew. `sent`, `order`: the
// query's poses (buildQuery).
function userMessage(message, sent, order) {
  const poseAt = (k) => (k < sent.length ? sent[k] : null);
  const strokeAt = (k, i) => {
    const pi = poseAt(k), s = order[k] && order[k][i];
    return pi !== null && s ? strokeWords(state.poses[pi], s) : `the ${ordinal(i + 1)} stroke`;
  };
  const posePrefix = (k) => (state.poses.length > 1 && poseAt(k) !== null ? `${capitalise(poseWords(poseAt(k)))}: ` : '');
  let text = message.replace(/^(query|image): /, '');
  // References inside the message: strokes of the pose at fault, other key poses, curves.
  const inner = (t, k) => t
    .replace(/poses\[(\d+)\]\.strokes\[(\d+)\](?:\.points)?/g, (_, a, i) => strokeAt(Number(a), Number(i)))
    .replace(/poses\[(\d+)\]/g, (_, a) => (poseAt(Number(a)) !== null ? poseWords(poseAt(Number(a))) : `key pose ${Number(a) + 1}`))
    .replace(/curves\[(\d+)\]/g, (_, c) => `the ${ordinal(Number(c) + 1)} curve`)
    .replace(/strokes\[(\d+)\]/g, (_, i) => strokeAt(k, Number(i)))
    .replace(/, or "part": "spine"\)/, ')');
  const m = /^poses\[(\d+)\](?:\.strokes\[(\d+)\])?((?:\.\w+|\[\d+\])*): (.*)$/s.exec(text);
  if (m) {
    const k = Number(m[1]), why = inner(m[4], k);
    if (m[2] !== undefined) {
      const point = /^\.points\[(\d+)\]/.exec(m[3]);  // "points[3][0]": its 4th point
      const who = strokeAt(k, Number(m[2])) + (point ? `, point ${Number(point[1]) + 1}` : '');
      text = posePrefix(k) + strokeSentence(who, why);
    } else {
      text = posePrefix(k) + (m[3] ? `${m[3].replace(/^\./, '')}: ` : '') + why;
    }
  } else {
    text = inner(text, 0);
  }
  return capitalise(text);
}

// ---- strokes the guided order names but that cannot be placed --------------------------

// In the guided order every stroke names its part, and the engine keeps a part as named:
// it refuses only strokes whose part it reads itself (engine/sketch/query.h read_parts,
// steps 1 and 5). So before a guided figure is sent, the page holds it to the same two
// rules and, as in any order, says what is wrong rather than searching with it:
//   - only the head is drawn closed: a loop (ends within a quarter of its length of each
//     other, its points' principal axes within 2:1: engine/sketch/query.cc is_loop) drawn
//     as another part is a second head;
//   - every part attaches within the figure's reach (the spine's length, or half the
//     longest open stroke when that is more) of an end of the spine: its nearer end, any
//     point of a loop.
function resampled(pts, n) {
  const total = pathLength(pts), out = [];
  for (let k = 0, i = 1, walked = 0; k < n; ++k) {
    const want = (total * k) / (n - 1);
    while (i < pts.length - 1 && walked + Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]) < want) {
      walked += Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]);
      ++i;
    }
    const a = pts[i - 1], b = pts[i], seg = Math.hypot(b[0] - a[0], b[1] - a[1]);
    const t = seg > 0 ? Math.max(0, Math.min(1, (want - walked) / seg)) : 0;
    out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
  }
  return out;
}
function isLoop(pts) {
  const len = pathLength(pts), [a, b] = [pts[0], pts[pts.length - 1]];
  if (!(len > 0 && pts.length >= 4 && Math.hypot(b[0] - a[0], b[1] - a[1]) < 0.25 * len)) return false;
  const r = resampled(pts, 32), cx = r.reduce((t, q) => t + q[0], 0) / r.length, cy = r.reduce((t, q) => t + q[1], 0) / r.length;
  let xx = 0, xy = 0, yy = 0;
  for (const [x, y] of r) { xx += (x - cx) ** 2; xy += (x - cx) * (y - cy); yy += (y - cy) ** 2; }
  const mean = (xx + yy) / 2, spread = Math.sqrt(Math.max(0, mean * mean - (xx * yy - xy * xy)));
  return mean + spread <= 4 * (mean - spread);
}
function guidedProblem(p) {
  const drawn = strokesOf(p), spine = drawn.find((s) => s.slot === 0), head = drawn.find((s) => s.slot === 1);
  if (!spine || !(pathLength(spine.points) > 0)) return null;
  const loop = new Map(drawn.map((s) => [s, isLoop(s.points)]));
  const longest = Math.max(0, ...drawn.filter((s) => !loop.get(s)).map((s) => pathLength(s.points)));
  const reach = Math.max(pathLength(spine.points), 0.5 * longest);
  const ends = [spine.points[0], spine.points[spine.points.length - 1]];
  for (const s of drawn) {
    if (s === spine) continue;
    if (loop.get(s) && s.slot !== 1)
      return head && loop.get(head)
        ? `${strokeWords(p, s)} is a second closed loop; only the head is drawn closed (${strokeWords(p, head, false)} is the head)`
        : `${strokeWords(p, s)} is a closed loop; only the head is drawn closed`;
    const from = loop.get(s) ? s.points : [s.points[0], s.points[s.points.length - 1]];
    const near = Math.min(...from.flatMap((q) => ends.map((e) => Math.hypot(q[0] - e[0], q[1] - e[1]))));
    if (near > reach)
      return `${strokeWords(p, s)} cannot be placed: it comes no nearer than ${Math.round(near)} canvas units to the ` +
        `ends of the spine, and a part attaches within ${Math.round(reach)} of the collar or the pelvis`;
  }
  return null;
}

let queryAbort = null;
async function runQuery() {
  const { sent, body, order } = buildQuery();
  const seq = ++state.querySeq;
  if (queryAbort) queryAbort.abort();
  state.poses.forEach((p, i) => { if (!sent.includes(i)) { p.answer = null; p.error = null; } });
  if (sent.length < 2 && !body.curves) state.combined = null;
  if (!sent.length) {
    document.body.dataset.busy = '0';
    $('query-status').textContent = '';
    renderResults();
    renderSketch();
    return;
  }
  // A guided stroke that cannot be placed: said, as the server says it in any order, and
  // not searched with (guidedProblem).
  const problem = freeOrder() ? null
    : sent.map((i) => [i, guidedProblem(state.poses[i])]).find(([, why]) => why);
  if (problem) {
    const [i, why] = problem;
    const message = capitalise((state.poses.length > 1 ? `${capitalise(poseWords(i))}: ` : '') + why);
    sent.forEach((k) => { state.poses[k].answer = null; state.poses[k].error = message; });
    state.combined = null;
    queryAbort = null;
    $('query-status').textContent = '';
    state.answered++;
    document.body.dataset.answered = String(state.answered);
    document.body.dataset.busy = '0';
    renderResults();
    renderSketch();
    return;
  }
  queryAbort = new AbortController();
  document.body.dataset.busy = '1';
  $('query-status').textContent = 'matching…';
  try {
    const answer = await postJson('/api/query', body, queryAbort.signal);
    if (seq !== state.querySeq) return;
    sent.forEach((poseIndex, k) => {
      state.poses[poseIndex].answer = answer.poses[k];
      state.poses[poseIndex].error = null;
      // Any order: each stroke takes the part the engine read it as, its slot and colour.
      const read = answer.poses[k].strokes;
      if (freeOrder() && read)
        read.forEach((r, j) => {
          const s = order[k][j];
          if (s && r.part in SLOT_OF_PART) Object.assign(s, { slot: SLOT_OF_PART[r.part], part: r.part, unread: false });
        });
    });
    // Several key poses or curves: one ranking of clips (Equations 3.5 and 3.6).
    state.combined = answer.results ? { results: answer.results, sent, curves: answer.curves || [] } : null;
    const ms = answer.milliseconds !== undefined ? answer.milliseconds
      : answer.poses.reduce((a, p) => a + p.milliseconds, 0);
    const what = state.combined
      ? `${sent.length} key pose${sent.length > 1 ? 's' : ''}${state.combined.curves.length ? ` + ${state.combined.curves.length} curve${state.combined.curves.length > 1 ? 's' : ''}` : ''} combined · `
      : '';
    const fig = pose().answer && pose().answer.figure;
    const partial = fig && fig.drawn < fig.compared
      ? ` · matched on ${fig.drawn} of ${fig.compared} joints (${fig.parts.join(', ').replaceAll('_', ' ')})` : '';
    // What the words of the filter left: "0 described as punch; 3 labelled punch".
    const words = (answer.text_words || [])
      .map((w) => `${w.described} described as ${w.word}; ${w.labelled} labelled ${w.word}`).join(' · ');
    const filtered = answer.text !== undefined ? ` · ${answer.clips_searched} clips (${words})` : '';
    $('query-status').textContent = `${what}${ms.toFixed(0)} ms · ${answer.backend}${partial}${filtered}`;
  } catch (e) {
    if (e.name === 'AbortError' || seq !== state.querySeq) return;
    const message = userMessage(e.message, sent, order);
    // Any order: the strokes read before keep their parts; those not read stay unread.
    sent.forEach((i) => { state.poses[i].answer = null; state.poses[i].error = message; });
    state.combined = null;
    $('query-status').textContent = '';
  }
  state.answered++;
  document.body.dataset.answered = String(state.answered);
  document.body.dataset.busy = '0';
  if (freeOrder()) renderParts();
  renderResults();
  renderSketch();
}

// What the matches list shows, one entry per clip: for a one-pose query the pose's own
// ranking; for several poses or curves the combined ranking, each entry showing where
// the active key pose matched in that clip.
function viewResults() {
  const p = pose(), c = state.combined;
  if (!c) {
    return (p.answer ? p.answer.results : []).map((r) => ({ ...r, pose: state.active, times: [r.time] }));
  }
  const k = c.sent.indexOf(state.active);
  if (k < 0) return [];
  return c.results.map((r) => {
    const hit = r.poses[k];
    const curves = r.curves.map((h) => `${h.joint.replace('_', ' ')} ${h.score.toFixed(2)}`).join(', ');
    return {
      ...hit, rank: r.rank, clip: r.clip, description: r.description, action: r.action, score: r.score,
      pose: state.active, poseScore: hit.score, times: r.poses.map((h) => h.time),
      extra: `pose ${r.pose_score.toFixed(3)}${r.curve_score !== null ? ` · curve ${r.curve_score.toFixed(3)}` : ''}` +
        (curves ? ` (${curves})` : ''),
    };
  });
}

function renderResults() {
  const p = pose(), list = $('results'), empty = $('results-empty');
  const results = viewResults();
  empty.hidden = results.length > 0;
  empty.classList.toggle('error', !!p.error);
  empty.textContent = p.error ? p.error
    : !hasSpine(p) ? (state.poses.length > 1 ? 'Draw this key pose\'s spine to add it to the query.'
      : 'Draw the spine to start: the matches follow every stroke.')
    : p.answer ? 'No matches.' : 'matching…';
  list.replaceChildren(...results.map((r) => resultCard(p, r)));
  renderKeyPoseHint(results);
}

// Mixed first results: among the first four that variety did not promote, two or more
// actions. One drawing is often several actions' pose (a raised leg: a kick or a dance
// step); a second key pose a moment later tells them apart (issue 26), so the page says
// so while there is one key pose.
function mixedActions(results) {
  const actions = new Set(results.filter((r) => !r.promoted).slice(0, 4).map((r) => r.action).filter(Boolean));
  return actions.size >= 2;
}

function renderKeyPoseHint(results) {
  const hint = $('key-pose-hint');
  const show = state.poses.length === 1 && !state.combined && results.length > 0 && mixedActions(results);
  hint.hidden = !show;
  const add = $('add-pose');
  if (add) add.classList.toggle('suggest', show);
  if (!show) return;
  const actions = [...new Set(results.filter((r) => !r.promoted).slice(0, 4).map((r) => r.action).filter(Boolean))];
  hint.innerHTML = `The first matches are different actions (${actions.map(escapeHtml).join(', ')}). ` +
    'Draw the pose a moment later on a second canvas (a kick\'s extension, a jump\'s flight) to tell them ' +
    'apart: <b>+ key pose</b>.';
}

function resultCard(p, r) {
  const li = document.createElement('li');
  li.className = 'result';
  li.dataset.clip = r.clip;
  li.dataset.snapshot = r.snapshot;
  if (state.selected && state.selected.clip === r.clip && state.selected.snapshot === r.snapshot)
    li.classList.add('selected');
  const thumb = document.createElement('canvas');
  li.append(thumb);
  const info = document.createElement('div');
  const swapped = [r.arms_swapped && 'arms', r.legs_swapped && 'legs'].filter(Boolean).join(', ');
  const at = r.extra ? `this pose ${r.poseScore.toFixed(3)} at ${r.time.toFixed(2)} s` : `at ${r.time.toFixed(2)} s`;
  // The clip's action, read from its description (engine/rank/action_labels.h); none: nothing.
  const action = r.action ? ` <span class="action">${escapeHtml(r.action)}</span>` : '';
  // Action variety moved it up to show another reading of the drawing.
  const promoted = r.promoted ? ' <span class="promoted" title="moved up by vary actions: another action the drawing may show">varied</span>' : '';
  // The estimated 3D pose error (the database's error model: eval --calibrate), on every card.
  const estimate = typeof r.error_estimate_deg === 'number'
    ? `<span class="estimate" title="estimated 3D pose error">~${Math.round(r.error_estimate_deg)}°</span> · ` : '';
  info.innerHTML = `
    <div class="name"><span>${escapeHtml(r.clip)}${action}${promoted}</span><span class="rank">#${r.rank}</span></div>
    <div class="desc">${escapeHtml(r.description || '')}</div>
    <div class="meta">${estimate}score ${r.score.toFixed(3)} · ${at}</div>
    ${r.extra ? `<div class="meta">${escapeHtml(r.extra)}</div>` : ''}
    <div class="meta">camera yaw ${deg(r.yaw)}, pitch ${deg(r.pitch)}${swapped ? ` · ${swapped} swapped` : ''}</div>
    <div class="score-bar"><i style="width:${Math.max(0, Math.min(1, r.score)) * 100}%"></i></div>`;
  li.append(info);
  drawThumbnail(thumb, p, r);
  li.onmouseenter = () => { state.hover = r; renderSketch(); };
  li.onmouseleave = () => { state.hover = null; renderSketch(); };
  li.onclick = () => selectResult(r);
  return li;
}

// The sketch in grey with the matched pose over it, fitted to the thumbnail.
function drawThumbnail(canvas, p, r) {
  const tw = 112, th = 84, ctx = setupCanvas(canvas, tw, th);
  const pts = [...p.items.flatMap((it) => it.points), ...r.overlay];
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const [x, y] of pts) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  const s = Math.min((tw - 12) / Math.max(x1 - x0, 1), (th - 12) / Math.max(y1 - y0, 1));
  ctx.translate(tw / 2 - s * (x0 + x1) / 2, th / 2 - s * (y0 + y1) / 2);
  ctx.scale(s, s);
  drawStrokes(ctx, p, 1.3 / s / 3, { grey: true });
  drawFigure(ctx, r.overlay, { width: 2 / s, dots: false });
}

const deg = (x) => `${Math.round(x) === 0 ? 0 : Math.round(x)}°`;

function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
}

// ---- the player: a clip (or the blend) from a camera, with a scrubber -----------------

const playerCanvas = $('player');
const PW = 640, PH = 340;
const playerCtx = setupCanvas(playerCanvas, PW, PH);
const player = {
  motion: null,       // {title, fps, count, parents, frames: Float32Array[] of 3*J, clip?}
  frame: 0,
  playing: false,
  yaw: 0, pitch: 10, matchedYaw: 0, matchedPitch: 10,
  matchTime: null,
  range: null,        // [start, end] seconds, for the timeline
  fit: null,
  last: 0,
  figure: null,       // the standard joints as last drawn (player pixels): where each bone is
};

function motionFit(m) {
  // Size of the figure over the whole motion, so the picture does not breathe.
  let ymin = Infinity, ymax = -Infinity, r = 0;
  for (const f of m.frames) {
    const rx = f[0], rz = f[2];
    for (let j = 0; j < f.length; j += 3) {
      ymin = Math.min(ymin, f[j + 1]);
      ymax = Math.max(ymax, f[j + 1]);
      r = Math.max(r, Math.hypot(f[j] - rx, f[j + 2] - rz));
    }
  }
  const height = Math.max(ymax - ymin, 1e-6);
  return { ymin, height, scale: Math.min(0.72 * PH / height, 0.4 * PW / Math.max(r, 1e-6)) };
}

function renderPlayer() {
  const ctx = playerCtx, m = player.motion;
  ctx.clearRect(0, 0, PW, PH);
  if (!m) {
    ctx.fillStyle = '#9ca3af';
    ctx.font = '15px system-ui, "DejaVu Sans", sans-serif';
    ctx.textAlign = 'center';
    ctx.fillText('Click a match to play its clip from the matched camera.', PW / 2, PH / 2);
    return;
  }
  const f = m.frames[player.frame], cam = cameraAxes(player.yaw, player.pitch), fit = player.fit;
  // Follow the root across the floor; the floor grid shows the motion.
  const ox = f[0], oz = f[2], oy = fit.ymin, s = fit.scale, gx = PW / 2, gy = PH * 0.84;
  const project = (x, y, z) => {
    const X = x - ox, Y = y - oy, Z = z - oz;
    return [gx + s * (cam.ex[0] * X + cam.ex[2] * Z), gy - s * (cam.ey[0] * X + cam.ey[1] * Y + cam.ey[2] * Z)];
  };
  const step = fit.height > 10 ? 50 : 0.5;  // a BVH in centimetres, or metres
  const n = 6;
  ctx.save();
  ctx.strokeStyle = '#e2e8f0';
  ctx.lineWidth = 1;
  const bx = Math.round(ox / step) * step, bz = Math.round(oz / step) * step;
  for (let k = -n; k <= n; ++k) {
    polyline(ctx, [project(bx + k * step, oy, bz - n * step), project(bx + k * step, oy, bz + n * step)]);
    polyline(ctx, [project(bx - n * step, oy, bz + k * step), project(bx + n * step, oy, bz + k * step)]);
  }
  ctx.restore();
  const joints = [];
  for (let j = 0; j < m.parents.length; ++j) joints.push(project(f[3 * j], f[3 * j + 1], f[3 * j + 2]));
  // Left limbs blue, right limbs red, the middle grey, as the renderer draws them.
  if (m.standard) {
    // A BVH of the standard skeleton (viewer/bvh_export.h): the same figure as a clip.
    player.figure = m.standard.map((b) => (b >= 0 ? joints[b] : null));
    drawFigure(ctx, player.figure, { width: 3.5, sides: true });
  } else if (m.clip) {
    player.figure = joints;
    drawFigure(ctx, joints, { width: 3.5, sides: true });
  } else {
    // Another skeleton's BVH: its joints' own names tell the sides.
    player.figure = null;
    drawFigure(ctx, joints, { width: 3.5, sides: true, dots: false, parents: m.parents, names: m.names || [] });
  }
  ctx.font = '12px system-ui, "DejaVu Sans", sans-serif';
  ctx.textAlign = 'right';
  ctx.fillStyle = SIDE_COLOR.right;
  ctx.fillText('right', PW - 10, 18);
  ctx.fillStyle = SIDE_COLOR.left;
  ctx.fillText('left', PW - 10 - ctx.measureText('right').width - 10, 18);
  ctx.fillStyle = '#6b7280';
  ctx.textAlign = 'left';
  const matched = player.yaw === player.matchedYaw && player.pitch === player.matchedPitch;
  ctx.fillText(`camera yaw ${deg(player.yaw)}, pitch ${deg(player.pitch)}${matched ? ' (matched)' : ''} · drag to turn, double-click to reset`, 10, 18);
  const t = player.frame / m.fps;
  if (player.range && t >= player.range[0] && t <= player.range[1]) {
    ctx.fillStyle = '#2563eb';
    ctx.fillText('in range', 10, PH - 10);
  }
  $('time-label').textContent = `${t.toFixed(2)} / ${((m.count - 1) / m.fps).toFixed(2)} s`;
  $('scrubber').value = player.frame;
  renderTimelinePlayhead();
}

function loadMotion(m, { yaw, pitch, matchTime = null, range = null }) {
  player.motion = m;
  player.fit = motionFit(m);
  player.yaw = player.matchedYaw = yaw;
  player.pitch = player.matchedPitch = pitch;
  player.matchTime = matchTime;
  player.frame = matchTime !== null ? Math.min(m.count - 1, Math.round(matchTime * m.fps)) : 0;
  player.range = range;
  const sc = $('scrubber');
  sc.max = m.count - 1;
  sc.disabled = false;
  $('play').disabled = false;
  const clipControls = !!m.clip;
  for (const id of ['mark-in', 'mark-out', 'range-start', 'range-end', 'add-range']) $(id).disabled = !clipControls;
  renderRange();
  renderPlayer();
}

async function selectResult(r) {
  state.selected = r;
  renderResults();
  await openClip(r.clip, { yaw: r.yaw, pitch: r.pitch, matchTime: r.time, times: r.times });
}

// `times`: where the key poses matched; the range offered spans them.
async function openClip(name, { yaw, pitch, matchTime = null, times = null }) {
  $('player-title').textContent = `loading ${name}…`;
  try {
    const c = await api(`/api/clip?name=${encodeURIComponent(name)}`);
    const frames = c.positions.map((f) => Float32Array.from(f));
    const duration = (frames.length - 1) / c.fps;
    // Half a second either side of the matched poses, cut to the clip: a range ready to add.
    const spots = times && times.length ? times : [matchTime !== null ? matchTime : duration / 2];
    const range = [Math.max(0, Math.min(...spots) - 0.5), Math.min(duration, Math.max(...spots) + 0.5)];
    loadMotion({ title: c.name, clip: c.name, fps: c.fps, count: frames.length, parents: PARENTS, frames },
      { yaw, pitch, matchTime, range });
    $('player-title').textContent = `${c.name}${c.description ? ' — ' + c.description : ''} · ${duration.toFixed(2)} s`;
    document.body.dataset.clip = c.name;
    play(true);
  } catch (e) {
    $('player-title').innerHTML = `<span class="error">${escapeHtml(e.message)}</span>`;
  }
}

function play(on) {
  player.playing = on && !!player.motion;
  $('play').textContent = player.playing ? '❚❚' : '▶';
  player.last = performance.now();
  if (player.playing) requestAnimationFrame(tick);
}
function tick(now) {
  if (!player.playing) return;
  const m = player.motion, dt = (now - player.last) / 1000;
  if (dt >= 1 / m.fps) {
    player.frame = (player.frame + Math.max(1, Math.round(dt * m.fps))) % m.count;
    player.last = now;
    renderPlayer();
  }
  requestAnimationFrame(tick);
}
$('play').onclick = () => play(!player.playing);
$('scrubber').oninput = (ev) => { play(false); player.frame = Number(ev.target.value); renderPlayer(); };

let orbit = null;
playerCanvas.addEventListener('pointerdown', (ev) => {
  if (!player.motion) return;
  orbit = { x: ev.clientX, y: ev.clientY, yaw: player.yaw, pitch: player.pitch };
  playerCanvas.setPointerCapture(ev.pointerId);
});
playerCanvas.addEventListener('pointermove', (ev) => {
  if (!orbit) return;
  player.yaw = (((orbit.yaw - (ev.clientX - orbit.x) * 0.5) % 360) + 360) % 360;
  player.pitch = Math.max(-10, Math.min(80, orbit.pitch + (ev.clientY - orbit.y) * 0.3));
  renderPlayer();
});
playerCanvas.addEventListener('pointerup', () => { orbit = null; });
playerCanvas.addEventListener('dblclick', () => {
  player.yaw = player.matchedYaw;
  player.pitch = player.matchedPitch;
  renderPlayer();
});

// The marked range, on the scrubber and in the two fields.
function renderRange() {
  const m = player.motion, band = $('range-band'), tick = $('match-tick');
  if (!m || !m.clip) { band.hidden = true; tick.hidden = true; return; }
  const duration = (m.count - 1) / m.fps, track = $('scrubber').getBoundingClientRect().width || 300;
  const thumb = 8, px = (t) => thumb + (track - 2 * thumb) * (duration > 0 ? t / duration : 0);
  tick.hidden = player.matchTime === null;
  if (player.matchTime !== null) tick.style.left = `${px(player.matchTime)}px`;
  if (player.range) {
    band.hidden = false;
    band.style.left = `${px(player.range[0])}px`;
    band.style.width = `${Math.max(2, px(player.range[1]) - px(player.range[0]))}px`;
    $('range-start').value = player.range[0].toFixed(2);
    $('range-end').value = player.range[1].toFixed(2);
  } else band.hidden = true;
  $('range-start').max = $('range-end').max = duration.toFixed(2);
  $('add-range').disabled = !player.range || player.range[1] - player.range[0] < 1 / FPS;
}
function setRange(start, end) {
  const m = player.motion, duration = (m.count - 1) / m.fps;
  start = Math.max(0, Math.min(duration, start));
  end = Math.max(0, Math.min(duration, end));
  player.range = start <= end ? [start, end] : [end, start];
  renderRange();
}
// In sets the start and keeps the end, Out the end and keeps the start; an In past the
// end starts a range that runs to the clip's end until Out is marked, an Out before the
// start one from the clip's start (so In then Out gives In-Out, whatever range was there).
function markIn(t) { setRange(t, player.range && player.range[1] > t ? player.range[1] : Infinity); }
function markOut(t) { setRange(player.range && player.range[0] < t ? player.range[0] : 0, t); }
$('mark-in').onclick = () => markIn(player.frame / player.motion.fps);
$('mark-out').onclick = () => markOut(player.frame / player.motion.fps);
$('range-start').onchange = (ev) => markIn(Number(ev.target.value));
$('range-end').onchange = (ev) => markOut(Number(ev.target.value));
$('add-range').onclick = () => {
  const m = player.motion;
  if (!m || !m.clip || !player.range) return;
  const [start, end] = player.range.map((t) => Math.round(t * 1000) / 1000);
  const prev = sortedTimeline().at(-1);
  // Like the viewer's default: start TRANSITION s before the previous range ends, at most
  // half of either range, so the two blend over the overlap.
  let at = 0;
  if (prev) {
    const overlap = Math.min(TRANSITION, (prev.end - prev.start) / 2, (end - start) / 2);
    at = Math.max(0, prev.at + (prev.end - prev.start) - overlap);
  }
  state.timeline.push({ clip: m.clip, start, end, at: Math.round(at * 1000) / 1000,
    yaw: player.matchedYaw, pitch: player.matchedPitch });
  invalidateBlend();
  renderTimeline();
};

// ---- the timeline: ranges on the output time axis ----------------------------------

const sortedTimeline = () => state.timeline.slice().sort((a, b) => a.at - b.at);
const outEnd = (r) => r.at + (r.end - r.start);
let timelinePxPerS = 80;

function renderTimeline() {
  const items = sortedTimeline(), lanes = $('lanes'), ruler = $('ruler');
  const total = Math.max(4, ...items.map(outEnd)) + 0.5;
  const width = Math.max($('timeline').clientWidth - 2, 200);
  timelinePxPerS = Math.max(30, width / total);
  const px = (t) => 8 + t * timelinePxPerS;
  const tickStep = timelinePxPerS > 90 ? 0.5 : timelinePxPerS > 45 ? 1 : 2;
  ruler.replaceChildren();
  ruler.style.width = lanes.style.width = `${px(total) + 8}px`;
  for (let t = 0; t <= total; t += tickStep) {
    const s = document.createElement('span');
    s.style.left = `${px(t)}px`;
    s.textContent = `${+t.toFixed(1)}s`;
    ruler.append(s);
  }
  const nodes = [];
  // Between neighbours: an overlap is a transition, a gap an interpolation (section 3.5).
  for (let i = 1; i < items.length; ++i) {
    const a = outEnd(items[i - 1]), b = items[i].at;
    if (Math.abs(b - a) < 1e-3) continue;
    const z = document.createElement('div');
    z.className = 'zone ' + (b < a ? 'overlap' : 'gap');
    z.style.left = `${px(Math.min(a, b))}px`;
    z.style.width = `${Math.abs(b - a) * timelinePxPerS}px`;
    z.innerHTML = `<span>${b < a ? 'transition' : 'interpolation'} ${Math.abs(b - a).toFixed(2)} s</span>`;
    nodes.push(z);
  }
  items.forEach((r, i) => {
    const bar = document.createElement('div');
    bar.className = `bar b${i % 2}`;
    bar.style.left = `${px(r.at)}px`;
    bar.style.width = `${Math.max(4, (r.end - r.start) * timelinePxPerS)}px`;
    bar.style.top = `${8 + (i % 2) * 32}px`;
    bar.innerHTML = `<b>${escapeHtml(r.clip)}</b>${r.start.toFixed(2)}–${r.end.toFixed(2)} s`;
    bar.title = `${r.clip} ${r.start.toFixed(2)}–${r.end.toFixed(2)} s, at ${r.at.toFixed(2)} s on the timeline: drag to move`;
    bar.addEventListener('pointerdown', (ev) => dragBar(ev, r, bar));
    nodes.push(bar);
  });
  const head = document.createElement('div');
  head.className = 'playhead';
  head.id = 'playhead';
  head.hidden = true;
  nodes.push(head);
  lanes.style.height = `${items.length > 1 ? 94 : 44}px`;
  lanes.replaceChildren(...nodes);
  renderRangeTable(items);
  $('blend').disabled = items.length === 0;
  const overlaps = items.slice(1).filter((r, i) => r.at < outEnd(items[i]) - 1e-3).length;
  const gaps = items.slice(1).filter((r, i) => r.at > outEnd(items[i]) + 1e-3).length;
  $('timeline-status').textContent = items.length
    ? `${items.length} range${items.length > 1 ? 's' : ''}, ${(Math.max(...items.map(outEnd))).toFixed(2)} s · ${overlaps} transition${overlaps === 1 ? '' : 's'}, ${gaps} interpolation${gaps === 1 ? '' : 's'}`
    : 'no ranges yet: mark a range of a clip and add it';
  renderTimelinePlayhead();
}

function renderRangeTable(items) {
  const tbody = document.querySelector('#ranges tbody');
  tbody.replaceChildren(...items.map((r, i) => {
    const tr = document.createElement('tr');
    const cell = (key) => {
      const td = document.createElement('td');
      const input = document.createElement('input');
      input.type = 'number';
      input.step = '0.05';
      input.min = '0';
      input.value = r[key].toFixed(2);
      input.dataset.key = key;
      input.onchange = () => {
        const v = Number(input.value);
        if (Number.isFinite(v) && v >= 0) r[key] = v;
        if (r.end < r.start) [r.start, r.end] = [r.end, r.start];
        invalidateBlend();
        renderTimeline();
      };
      td.append(input);
      return td;
    };
    const name = document.createElement('td');
    name.textContent = r.clip;
    const num = document.createElement('td');
    num.textContent = i + 1;
    const del = document.createElement('td');
    const b = document.createElement('button');
    b.textContent = '×';
    b.title = 'Remove this range';
    b.onclick = () => { state.timeline.splice(state.timeline.indexOf(r), 1); invalidateBlend(); renderTimeline(); };
    del.append(b);
    tr.append(num, name, cell('start'), cell('end'), cell('at'), del);
    return tr;
  }));
}

function dragBar(ev, r, bar) {
  ev.preventDefault();
  const x0 = ev.clientX, at0 = r.at;
  bar.setPointerCapture(ev.pointerId);
  bar.style.cursor = 'grabbing';
  const move = (e) => {
    // Snap to output frames.
    r.at = Math.max(0, Math.round((at0 + (e.clientX - x0) / timelinePxPerS) * FPS) / FPS);
    bar.style.left = `${8 + r.at * timelinePxPerS}px`;
  };
  const up = () => {
    bar.removeEventListener('pointermove', move);
    bar.removeEventListener('pointerup', up);
    invalidateBlend();
    renderTimeline();
  };
  bar.addEventListener('pointermove', move);
  bar.addEventListener('pointerup', up);
}

function renderTimelinePlayhead() {
  const head = $('playhead');
  if (!head) return;
  const m = player.motion;
  head.hidden = !(m && m.blend);
  if (!head.hidden) head.style.left = `${8 + (player.frame / m.fps) * timelinePxPerS}px`;
}

// ---- blending ----------------------------------------------------------------------

function invalidateBlend() {
  state.blendBvh = null;
  $('download').disabled = true;
  $('blend-status').textContent = '';
}

function timelineJson() {
  const items = sortedTimeline();
  return {
    fps: FPS,
    camera: { yaw: items[0].yaw, pitch: items[0].pitch },
    ranges: items.map((r) => ({ clip: r.clip, start: r.start, end: r.end, at: r.at })),
  };
}

$('blend').onclick = async () => {
  if (!state.timeline.length) return;
  const status = $('blend-status');
  status.textContent = 'blending…';
  $('blend').disabled = true;
  try {
    const tl = timelineJson();
    const bvh = await api('/api/blend', {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(tl),
    });
    const m = parseBvh(bvh);
    state.blendBvh = bvh;
    $('download').disabled = false;
    status.textContent = `blend.bvh: ${m.count} frames at ${m.fps.toFixed(0)} fps, ${((m.count - 1) / m.fps).toFixed(2)} s`;
    loadMotion({ ...m, title: 'blend', blend: true }, { yaw: tl.camera.yaw, pitch: tl.camera.pitch });
    $('player-title').textContent = `the blend of ${tl.ranges.length} ranges · ${((m.count - 1) / m.fps).toFixed(2)} s`;
    state.selected = null;
    renderResults();
    play(true);
  } catch (e) {
    status.innerHTML = `<span class="error">${escapeHtml(e.message)}</span>`;
  }
  $('blend').disabled = state.timeline.length === 0;
};

$('download').onclick = () => {
  if (!state.blendBvh) return;
  const url = URL.createObjectURL(new Blob([state.blendBvh], { type: 'text/plain' }));
  const a = document.createElement('a');
  a.href = url;
  a.download = 'sketch2mocap-blend.bvh';
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
};

// A BVH file as joint positions per frame, for the preview: the file that downloads is
// the one that plays.
function parseBvh(text) {
  const tok = text.split(/\s+/).filter(Boolean);
  let i = 0;
  const next = () => tok[i++];
  const expect = (w) => { const t = next(); if (t !== w) throw new Error(`BVH: expected ${w}, found ${t}`); };
  const joints = [];
  const readJoint = (parent, end, name) => {
    const j = { parent, name, offset: [0, 0, 0], channels: [] };
    joints.push(j);
    const index = joints.length - 1;
    expect('{');
    for (;;) {
      const t = next();
      if (t === '}') break;
      if (t === 'OFFSET') j.offset = [Number(next()), Number(next()), Number(next())];
      else if (t === 'CHANNELS') { const n = Number(next()); for (let k = 0; k < n; ++k) j.channels.push(next()); }
      else if (t === 'JOINT') readJoint(index, false, next());
      else if (t === 'End') { next(); readJoint(index, true, null); }
      else if (t === undefined) throw new Error('BVH: the hierarchy ends early');
    }
    if (end) j.channels = [];
  };
  expect('HIERARCHY');
  expect('ROOT');
  readJoint(-1, false, next());
  expect('MOTION');
  expect('Frames:');
  const count = Number(next());
  expect('Frame');
  expect('Time:');
  const frameTime = Number(next());
  const perFrame = joints.reduce((a, j) => a + j.channels.length, 0);
  const frames = [];
  const rot = (axis, deg) => {
    const a = deg * Math.PI / 180, c = Math.cos(a), s = Math.sin(a);
    if (axis === 'X') return [1, 0, 0, 0, c, -s, 0, s, c];
    if (axis === 'Y') return [c, 0, s, 0, 1, 0, -s, 0, c];
    return [c, -s, 0, s, c, 0, 0, 0, 1];
  };
  const mul = (a, b) => {
    const r = new Array(9);
    for (let row = 0; row < 3; ++row)
      for (let col = 0; col < 3; ++col)
        r[row * 3 + col] = a[row * 3] * b[col] + a[row * 3 + 1] * b[3 + col] + a[row * 3 + 2] * b[6 + col];
    return r;
  };
  const apply = (m, v) => [m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
    m[6] * v[0] + m[7] * v[1] + m[8] * v[2]];
  for (let f = 0; f < count; ++f) {
    const out = new Float32Array(joints.length * 3), world = [];
    for (let j = 0; j < joints.length; ++j) {
      const J = joints[j];
      const t = J.offset.slice();
      let R = [1, 0, 0, 0, 1, 0, 0, 0, 1];
      for (const ch of J.channels) {
        const v = Number(tok[i++]);
        if (ch.endsWith('position')) t['XYZ'.indexOf(ch[0])] += v;
        else R = mul(R, rot(ch[0], v));
      }
      if (J.parent < 0) {
        world.push(R);
        out.set(t, 0);
      } else {
        const P = world[J.parent], o = apply(P, t);
        world.push(mul(P, R));
        out.set([out[3 * J.parent] + o[0], out[3 * J.parent + 1] + o[1], out[3 * J.parent + 2] + o[2]], 3 * j);
      }
    }
    frames.push(out);
  }
  if (count < 1 || i > tok.length || tok.length - i >= Math.max(perFrame, 1))
    throw new Error(`BVH: ${count} frames of ${perFrame} values announced, the data does not match`);
  // The BVH joint at each standard joint's point, when the names are the standard ones.
  const byName = new Map(joints.map((j, k) => [j.name, k]));
  const names = Object.keys(JOINT);
  const standard = names.length && names.every((n) => n.endsWith('_dummy') || byName.has(n))
    ? names.map((n) => (byName.has(n) ? byName.get(n) : -1)) : null;
  return { fps: 1 / frameTime, count, parents: joints.map((j) => j.parent), names: joints.map((j) => j.name), frames,
    standard };
}

// ---- the database window -----------------------------------------------------------

function renderDatabase(db) {
  const tbody = document.querySelector('#clips tbody');
  tbody.replaceChildren(...db.clips.map((c) => {
    const tr = document.createElement('tr');
    tr.dataset.clip = c.name;
    tr.innerHTML = `<td>${escapeHtml(c.name)}</td><td>${c.duration.toFixed(2)} s</td><td>${c.snapshot_count}</td><td class="muted">${escapeHtml(c.description || '')}</td>`;
    tr.onclick = () => { state.selected = null; renderResults(); openClip(c.name, { yaw: 0, pitch: 10 }); };
    return tr;
  }));
}
const showTab = (which) => {
  $('tab-matches').classList.toggle('active', which === 'matches');
  $('tab-database').classList.toggle('active', which === 'database');
  $('matches-view').hidden = which !== 'matches';
  $('database-view').hidden = which !== 'database';
};
$('tab-matches').onclick = () => showTab('matches');
$('tab-database').onclick = () => showTab('database');

// ---- keys, start -----------------------------------------------------------------------

document.addEventListener('keydown', (ev) => {
  if (ev.target.tagName === 'INPUT' || ev.target.tagName === 'SELECT') return;
  if ((ev.ctrlKey || ev.metaKey) && ev.key === 'z') { ev.preventDefault(); undo(); return; }
  if (ev.key === ' ' && player.motion) { ev.preventDefault(); play(!player.playing); }
  if (ev.key === 'i' && !$('mark-in').disabled) $('mark-in').click();
  if (ev.key === 'o' && !$('mark-out').disabled) $('mark-out').click();
});
window.addEventListener('resize', () => { renderTimeline(); renderRange(); });

function renderAll() {
  renderPoseTabs();
  renderParts();
  renderSketch();
  renderResults();
}

async function start() {
  renderAll();
  renderPlayer();
  renderTimeline();
  try {
    const [skeleton, db] = await Promise.all([api('/api/skeleton'), api('/api/database')]);
    PARENTS = skeleton.joints.map((j) => j.parent);
    JOINT = Object.fromEntries(skeleton.joints.map((j, i) => [j.name, i]));
    JOINT_NAMES = skeleton.joints.map((j) => j.name);
    LIMITS = { ...LIMITS, ...(db.limits || {}) };
    state.features = db.features || state.features;
    $('db-summary').textContent =
      `${db.database} · ${db.clips.length} clips · ${db.snapshots} snapshots · ${db.backend}`;
    renderDatabase(db);
    const curves = !!state.features.curves;
    $('tool-curve').disabled = !curves;
    $('tool-curve').title = curves ? 'Draw a joint\'s trajectory' : 'curve matching is not in this engine yet';
    document.body.dataset.ready = '1';
  } catch (e) {
    $('db-summary').innerHTML = `<span class="error">cannot reach the server: ${escapeHtml(e.message)}</span>`;
  }
}
start();
