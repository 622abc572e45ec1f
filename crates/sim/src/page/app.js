// dancebot's dance page: the data (JSON, numbers packed by page/pack.rs) and three.js are
// inside this file; the song lies next to it. Test hooks: `?t=5` seeks at load,
// `window.__dancebot` exposes the state (time, frame, audio time) and a few actions.

// three.js is an ES module; from a file:// page a module can only come from a blob URL
// (a relative import would be a cross-origin fetch, which Chromium refuses for file://).
const threeSrc = document.getElementById('three-src').textContent;
const THREE = await import(URL.createObjectURL(new Blob([threeSrc], { type: 'text/javascript' })));
const D = JSON.parse(document.getElementById('dancebot-data').textContent);
const $ = (id) => document.getElementById(id);

// ---- data ---------------------------------------------------------------------------
function unpack(p) {
  const bin = atob(p.b64);
  const n = p.rows * p.cols;
  const v = new Float32Array(n);
  const wide = p.bits !== 8;
  for (let i = 0; i < n; i++) {
    const q = wide ? bin.charCodeAt(2 * i) | (bin.charCodeAt(2 * i + 1) << 8) : bin.charCodeAt(i);
    const c = i % p.cols;
    v[i] = p.min[c] + p.step[c] * q;
  }
  return { rows: p.rows, cols: p.cols, v, at: (r, c) => v[r * p.cols + c] };
}
const planned = { fps: D.planned.fps, m: unpack(D.planned.poses) };
const sim = D.sim ? { fps: D.sim.fps, m: unpack(D.sim.poses) } : null;
const human = D.human ? { fps: D.human.fps, m: unpack(D.human.segments) } : null;
const strips = unpack(D.timeline.strips);
const J = D.robot.joint_names.length;
const duration = D.duration_s;
const fps = planned.fps;
const height = Math.max(D.robot.height_m, 0.1);

// ---- scene --------------------------------------------------------------------------
const view = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.shadowMap.enabled = true;
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xeef1f5);
// Fog the far floor into the background, so the floor has no visible edge.
scene.fog = new THREE.Fog(0xeef1f5, 10 * height, 30 * height);
const camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
camera.up.set(0, 0, 1); // the robot's world is z-up, like the URDF
scene.add(new THREE.HemisphereLight(0xffffff, 0x8890a0, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(2 * height, -1.5 * height, 4 * height);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
const sc = sun.shadow.camera;
sc.left = sc.bottom = -3 * height; sc.right = sc.top = 3 * height; sc.near = 0.01; sc.far = 12 * height;
scene.add(sun, sun.target);
const floor = new THREE.Mesh(new THREE.PlaneGeometry(40, 40), new THREE.MeshStandardMaterial({ color: 0xd8dce2 }));
floor.receiveShadow = true;
scene.add(floor);
const grid = new THREE.GridHelper(40, Math.round(40 / (height / 2)), 0xb0b6c0, 0xc4c9d0);
grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z; our floor is x-y
grid.position.z = 0.0005;
scene.add(grid);

function geometry(v) {
  const [a, b, c] = v.size;
  switch (v.kind) {
    case 'box': return new THREE.BoxGeometry(a, b, c);
    // URDF cylinders and capsules run along z; three.js builds them along y.
    case 'cylinder': return new THREE.CylinderGeometry(a, a, b, 20).rotateX(Math.PI / 2);
    case 'capsule': return new THREE.CapsuleGeometry(a, b, 4, 14).rotateX(Math.PI / 2);
    case 'mesh': {
      // A URDF mesh (STL/OBJ/DAE, read by the retargeter): unwelded so every face is flat
      // shaded, as CAD parts look.
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(v.vertices, 3));
      g.setIndex(v.triangles);
      const flat = g.toNonIndexed();
      flat.computeVertexNormals();
      return flat;
    }
    default: return new THREE.SphereGeometry(a, 20, 14);
  }
}

// One robot: a group per URDF link, nested through a group per joint origin, so every
// link frame is the URDF's own (parent · origin · rotation about the axis).
function buildRobot(material) {
  const links = D.robot.links.map((l) => {
    const g = new THREE.Group();
    g.name = l.name;
    for (const v of l.visuals) {
      const mesh = new THREE.Mesh(geometry(v), material);
      mesh.position.set(...v.xyz);
      mesh.quaternion.set(...v.quat);
      mesh.castShadow = true;
      g.add(mesh);
    }
    return g;
  });
  const joints = D.robot.joints.map((j) => {
    const frame = new THREE.Group();
    frame.position.set(...j.xyz);
    frame.quaternion.set(...j.quat);
    links[j.parent].add(frame);
    frame.add(links[j.child]);
    return { child: links[j.child], axis: new THREE.Vector3(...j.axis), dof: j.dof };
  });
  const root = links[D.robot.root];
  scene.add(root);
  return { root, links, joints };
}
function setPose(robot, motion, k) {
  const m = motion.m, c = m.cols, o = k * c, v = m.v;
  robot.root.position.set(v[o], v[o + 1], v[o + 2]);
  robot.root.quaternion.set(v[o + 3], v[o + 4], v[o + 5], v[o + 6]).normalize();
  for (const j of robot.joints) {
    if (j.dof === null || j.dof === undefined) continue;
    j.child.quaternion.setFromAxisAngle(j.axis, v[o + 7 + j.dof]);
  }
}
const robotColour = 0x3050d0;
const plannedRobot = buildRobot(new THREE.MeshStandardMaterial({ color: robotColour, roughness: 0.55, metalness: 0.1 }));
const simRobot = sim ? buildRobot(new THREE.MeshStandardMaterial({ color: 0xe07020, transparent: true, opacity: 0.45, depthWrite: false })) : null;
if (simRobot) simRobot.root.traverse((o) => { o.castShadow = false; });

// The human: its 15 key segments as rods, scaled to the robot's height in page/mod.rs.
const humanMaterial = new THREE.MeshStandardMaterial({ color: 0xb04030, roughness: 0.7, transparent: true, opacity: 1 });
const rod = new THREE.CylinderGeometry(1, 1, 1, 10);
const humanRods = human ? Array.from({ length: 15 }, () => {
  const m = new THREE.Mesh(rod, humanMaterial);
  m.castShadow = true;
  scene.add(m);
  return m;
}) : [];
const Y = new THREE.Vector3(0, 1, 0), va = new THREE.Vector3(), vb = new THREE.Vector3(), vd = new THREE.Vector3();
function humanOffset() {
  return $('humanmode').value === 'beside' ? 1.3 * height : 0;
}
function setHuman(t) {
  if (!human) return;
  const mode = $('humanmode').value;
  const k = Math.min(Math.max(Math.floor(t * human.fps + 1e-6), 0), human.m.rows - 1);
  const off = humanOffset(), r = 0.025 * height;
  humanMaterial.opacity = mode === 'overlay' ? 0.45 : 1;
  humanMaterial.depthWrite = mode !== 'overlay';
  for (let s = 0; s < 15; s++) {
    const at = (c) => human.m.at(k, 6 * s + c);
    va.set(at(0), at(1) + off, at(2));
    vb.set(at(3), at(4) + off, at(5));
    vd.subVectors(vb, va);
    const len = vd.length();
    const m = humanRods[s];
    m.visible = mode !== 'off' && len > 1e-6;
    if (!m.visible) continue;
    m.position.addVectors(va, vb).multiplyScalar(0.5);
    m.quaternion.setFromUnitVectors(Y, vd.normalize());
    m.scale.set(r, len, r);
  }
}

// ---- camera: orbit (drag), zoom (wheel), follow ---------------------------------------
const orbit = { az: -0.6, el: 0.28, dist: 3.6 * height, target: new THREE.Vector3(0, 0, 0.5 * height) };
function placeCamera() {
  const { az, el, dist, target } = orbit;
  camera.position.set(target.x + dist * Math.cos(el) * Math.cos(az), target.y + dist * Math.cos(el) * Math.sin(az), target.z + dist * Math.sin(el));
  camera.lookAt(target);
}
let drag = null;
renderer.domElement.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY }; renderer.domElement.setPointerCapture(e.pointerId); });
renderer.domElement.addEventListener('pointerup', () => { drag = null; });
renderer.domElement.addEventListener('pointermove', (e) => {
  if (!drag) return;
  orbit.az -= (e.clientX - drag.x) * 0.008;
  orbit.el = Math.min(1.45, Math.max(-0.05, orbit.el + (e.clientY - drag.y) * 0.006));
  drag = { x: e.clientX, y: e.clientY };
  dirty = true;
});
renderer.domElement.addEventListener('wheel', (e) => {
  e.preventDefault();
  orbit.dist = Math.min(30 * height, Math.max(0.8 * height, orbit.dist * Math.exp(e.deltaY * 0.001)));
  dirty = true;
}, { passive: false });
function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  drawStrips();
  dirty = true;
}

// ---- time: the song is the clock while it plays --------------------------------------
const audio = $('song');
let audioOk = false;
if (D.audio) {
  audio.src = D.audio;
  audio.addEventListener('canplay', () => { audioOk = true; });
  audio.addEventListener('error', () => {
    audioOk = false;
    $('about').textContent += ' · the song ' + D.audio + ' could not be loaded; playing silent';
  });
}
const state = { t: 0, playing: false, rate: 1, loop: null, wall: 0 };
let dirty = true;
function frameAt(t) { return Math.min(Math.max(Math.floor(t * fps + 1e-6), 0), planned.m.rows - 1); }
function seek(t) {
  state.t = Math.min(Math.max(t, 0), duration);
  if (D.audio && audioOk) audio.currentTime = state.t;
  state.wall = performance.now();
  dirty = true;
}
async function play() {
  if (state.t >= duration - 1e-3) seek(state.loop ? state.loop[0] : 0);
  state.playing = true;
  state.wall = performance.now();
  $('play').textContent = '❚❚';
  if (D.audio && audioOk) {
    audio.playbackRate = state.rate;
    audio.currentTime = state.t;
    try { await audio.play(); } catch (e) {
      // Autoplay refused (no user gesture yet): the dance plays on the page's own clock.
      $('about').textContent = ' · sound blocked by the browser: ' + e.name;
    }
  }
}
function pause() {
  state.playing = false;
  audio.pause();
  $('play').textContent = '▶';
}
$('play').addEventListener('click', () => (state.playing ? pause() : play()));
document.addEventListener('keydown', (e) => { if (e.code === 'Space' && e.target.tagName !== 'INPUT') { e.preventDefault(); $('play').click(); } });
$('scrub').max = duration;
$('scrub').addEventListener('input', () => seek(parseFloat($('scrub').value)));
$('speed').addEventListener('change', () => { state.rate = parseFloat($('speed').value); audio.playbackRate = state.rate; });
$('loop').addEventListener('change', () => {
  if ($('loop').checked && !state.loop) state.loop = [0, duration];
  drawLoop();
});
for (const id of ['humanmode', 'showsim', 'follow']) $(id).addEventListener('change', () => { dirty = true; });
if (!sim) $('simlabel').style.display = 'none';

function advance(now) {
  if (!state.playing) return;
  if (D.audio && audioOk && !audio.paused) {
    state.t = audio.currentTime;
  } else {
    state.t += ((now - state.wall) / 1000) * state.rate;
  }
  state.wall = now;
  const looping = $('loop').checked && state.loop;
  if (looping && state.t >= state.loop[1]) seek(state.loop[0]);
  else if (state.t >= duration) { state.t = duration; pause(); }
  dirty = true;
}

// ---- strips ---------------------------------------------------------------------------
const stripsEl = $('strips');
const lanes = [];
const cols = { com: 0, zmp: 1, stance: 2, close: 4, speed: 4 + J };
function addStrip(name, h, draw, title) {
  const row = document.createElement('div');
  row.className = 'strip';
  row.innerHTML = '<div class="name"></div><div class="lane"><canvas></canvas></div>';
  row.querySelector('.name').textContent = name;
  if (title) row.title = title;
  stripsEl.appendChild(row);
  const lane = row.querySelector('.lane');
  const canvas = lane.querySelector('canvas');
  lanes.push({ lane, canvas, h, draw });
  return lane;
}
const xOf = (t, w) => (t / duration) * w;
// Per pixel column the worst value among the frames it covers, so a one-frame spike shows.
function columnMax(w, f) {
  const out = new Float32Array(w);
  for (let x = 0; x < w; x++) {
    const a = Math.floor((x / w) * strips.rows), b = Math.max(a + 1, Math.floor(((x + 1) / w) * strips.rows));
    let m = -Infinity;
    for (let k = a; k < b && k < strips.rows; k++) m = Math.max(m, f(k));
    out[x] = m;
  }
  return out;
}
function heat(v) { // 0 → pale, 0.8 → orange, 1 → red, beyond → dark red
  if (!(v > 0)) return 'rgb(246,246,246)';
  if (v > 1) return 'rgb(110,0,40)';
  const r = 246 - 26 * v, g = Math.round(246 - 226 * v * v), b = Math.round(246 - 216 * v);
  return `rgb(${Math.round(r)},${g},${b})`;
}
addStrip('beats', 14, (g, w, h) => {
  g.fillStyle = '#999';
  for (const b of D.timeline.beats_s) g.fillRect(xOf(b, w), h * 0.45, 1, h * 0.55);
  g.fillStyle = '#222';
  for (const b of D.timeline.downbeats_s) g.fillRect(xOf(b, w) - 0.5, 0, 2, h);
}, 'beats (grey) and downbeats (black)');
for (const [s, name] of [[0, 'stance left'], [1, 'stance right']]) {
  addStrip(name, 10, (g, w, h) => {
    g.fillStyle = s === 0 ? '#3c78c8' : '#dc7828';
    const col = columnMax(w, (k) => strips.at(k, cols.stance + s));
    for (let x = 0; x < w; x++) if (col[x] > 0.5) g.fillRect(x, 1, 1, h - 2);
  });
}
addStrip('COM margin', 42, (g, w, h) => {
  let lo = 0, hi = 0.001;
  for (let k = 0; k < strips.rows; k++) { const m = strips.at(k, cols.com); if (isFinite(m)) { lo = Math.min(lo, m); hi = Math.max(hi, m); } }
  const y = (m) => h - 3 - ((m - lo) / (hi - lo || 1)) * (h - 6);
  g.fillStyle = '#c03030'; g.fillRect(0, y(0), w, 1);
  g.strokeStyle = '#2050c0'; g.beginPath();
  const col = columnMax(w, (k) => -strips.at(k, cols.com));
  for (let x = 0; x < w; x++) { const py = y(-col[x]); x ? g.lineTo(x, py) : g.moveTo(x, py); }
  g.stroke();
  g.fillStyle = '#777'; g.font = '10px sans-serif';
  g.fillText(`${(hi * 1000).toFixed(0)} mm`, 2, 10); g.fillText(`${(lo * 1000).toFixed(0)} mm`, 2, h - 2);
}, 'centre-of-mass margin inside the support polygon (red: 0)');
function jointHeat(name, base) {
  const rh = 3;
  addStrip(name, J * rh, (g, w) => {
    for (let j = 0; j < J; j++) {
      const col = columnMax(w, (k) => strips.at(k, base + j));
      for (let x = 0; x < w; x++) { g.fillStyle = heat(col[x]); g.fillRect(x, j * rh, 1, rh); }
    }
  }, `one row per joint, top to bottom: ${D.robot.joint_names.join(', ')}`);
}
jointHeat('limit closeness', cols.close);
jointHeat('speed / servo', cols.speed);
const attLane = addStrip('attenuation', 14, () => {}, 'spans where the retargeter reduced amplitude (click to seek)');
const markLane = addStrip('checks', 14, () => {}, 'failed checks (red) and simulated events (orange); click to seek');

function drawStrips() {
  for (const l of lanes) {
    const w = Math.max(l.lane.clientWidth, 10);
    l.canvas.width = w; l.canvas.height = l.h;
    l.canvas.style.height = l.h + 'px';
    const g = l.canvas.getContext('2d');
    g.clearRect(0, 0, w, l.h);
    l.draw(g, w, l.h);
  }
  drawLoop();
}
function laneLeft() { const a = lanes[0].lane.getBoundingClientRect(), s = stripsEl.getBoundingClientRect(); return [a.left - s.left, a.width]; }
function seekTo(t, how) { pause(); seek(t); if (how) $('readout').textContent = how; }

for (const s of D.timeline.spans) {
  const el = document.createElement('div');
  el.className = 'span';
  el.style.left = (100 * s.start_s / duration) + '%';
  el.style.width = Math.max(0.2, 100 * (s.end_s - s.start_s) / duration) + '%';
  el.style.top = '2px';
  el.style.opacity = String(0.35 + 0.65 * (1 - s.min_amplitude));
  el.title = `${s.part} attenuated to ${(100 * s.min_amplitude).toFixed(0)} % (${s.start_s.toFixed(2)}–${s.end_s.toFixed(2)} s)`;
  el.addEventListener('click', (e) => { e.stopPropagation(); seekTo(s.start_s, el.title); });
  attLane.appendChild(el);
}
const failList = $('failures');
D.timeline.markers.forEach((m, i) => {
  const where = m.t_s === null ? ' (the check gives no moment)' : ` — ${m.t_s.toFixed(2)} s`;
  if (m.kind === 'check') {
    const li = document.createElement('li');
    li.textContent = m.label + where;
    if (m.t_s !== null) li.addEventListener('click', () => seekTo(m.t_s, m.label));
    failList.appendChild(li);
  }
  if (m.t_s === null) return;
  const el = document.createElement('div');
  el.className = 'marker ' + m.kind;
  el.dataset.kind = m.kind;
  el.dataset.index = i;
  el.dataset.frame = m.frame;
  el.style.left = (100 * m.t_s / duration) + '%';
  el.title = m.label;
  el.addEventListener('click', (e) => { e.stopPropagation(); seekTo(m.t_s, m.label); });
  markLane.appendChild(el);
});

// Click on the strips seeks; shift-drag chooses the loop.
let sel = null;
stripsEl.addEventListener('pointerdown', (e) => {
  const [left, w] = laneLeft();
  const t = ((e.clientX - stripsEl.getBoundingClientRect().left - left) / w) * duration;
  if (t < 0 || t > duration) return;
  if (e.shiftKey) { sel = t; state.loop = [t, t]; } else seek(t);
});
stripsEl.addEventListener('pointermove', (e) => {
  const [left, w] = laneLeft();
  const t = Math.min(Math.max(((e.clientX - stripsEl.getBoundingClientRect().left - left) / w) * duration, 0), duration);
  if (sel !== null) { state.loop = [Math.min(sel, t), Math.max(sel, t)]; $('loop').checked = true; drawLoop(); }
  const k = frameAt(t);
  let worstJ = 0, worst = -1;
  for (let j = 0; j < J; j++) { const v = strips.at(k, cols.close + j); if (v > worst) { worst = v; worstJ = j; } }
  let fastJ = 0, fast = -1;
  for (let j = 0; j < J; j++) { const v = strips.at(k, cols.speed + j); if (v > fast) { fast = v; fastJ = j; } }
  $('readout').textContent = `${t.toFixed(2)} s · COM margin ${(strips.at(k, cols.com) * 1000).toFixed(1)} mm · closest to a limit ${D.robot.joint_names[worstJ]} ${(100 * worst).toFixed(0)} % · fastest ${D.robot.joint_names[fastJ]} ${(100 * fast).toFixed(0)} % of its servo`;
});
window.addEventListener('pointerup', () => { sel = null; });
function drawLoop() {
  const el = $('loopsel');
  if (!lanes.length || !state.loop || !$('loop').checked) { el.style.display = 'none'; return; }
  const [left, w] = laneLeft();
  el.style.display = 'block';
  el.style.left = left + xOf(state.loop[0], w) + 'px';
  el.style.width = Math.max(2, xOf(state.loop[1] - state.loop[0], w)) + 'px';
}

// ---- header ---------------------------------------------------------------------------
$('title').textContent = D.title;
$('verdict').textContent = D.passed ? 'PASS' : 'FAIL';
$('verdict').className = 'badge ' + (D.passed ? 'pass' : 'fail');
$('about').textContent = `${D.robot.name} · ${D.backend} check · ${duration.toFixed(1)} s at ${fps} fps · three.js ${D.three_version}`;
$('legend').innerHTML = '<b class="r">■</b> robot as planned' + (sim ? ' · <b class="s">■</b> simulated (MuJoCo)' : '') + (human ? ' · <b class="h">■</b> the human dance, scaled to the robot' : '') +
  (D.robot.meshes_skipped.length ? ` · ${D.robot.meshes_skipped.length} mesh visuals not drawn` : '');

// ---- render loop ------------------------------------------------------------------------
const v3 = new THREE.Vector3();
function render(now) {
  advance(now);
  if (dirty) {
    const k = frameAt(state.t);
    setPose(plannedRobot, planned, k);
    if (simRobot) {
      simRobot.root.visible = $('showsim').checked;
      setPose(simRobot, sim, Math.min(Math.floor(state.t * sim.fps + 1e-6), sim.m.rows - 1));
    }
    setHuman(state.t);
    if ($('follow').checked) {
      const o = k * planned.m.cols;
      orbit.target.set(planned.m.v[o], planned.m.v[o + 1] + humanOffset() / 2 * (human ? 1 : 0), 0.5 * height);
    }
    sun.target.position.copy(orbit.target);
    sun.position.set(orbit.target.x + 2 * height, orbit.target.y - 1.5 * height, 4 * height);
    placeCamera();
    renderer.render(scene, camera);
    $('clock').textContent = `${state.t.toFixed(2)} / ${duration.toFixed(2)} s`;
    $('scrub').value = state.t;
    const [left, w] = laneLeft();
    $('cursor').style.left = left + xOf(state.t, w) + 'px';
    dirty = state.playing;
    hook.frame = k;
  }
  hook.t = state.t;
  hook.playing = state.playing;
  hook.audioTime = D.audio ? audio.currentTime : null;
  requestAnimationFrame(render);
}

// ---- test hooks -------------------------------------------------------------------------
// The planned robot's bounding box on the screen (CSS pixels, page coordinates) and its link
// origins in the world, for the browser tests.
function robotBox() {
  const r = renderer.domElement.getBoundingClientRect();
  const box = new THREE.Box3().setFromObject(plannedRobot.root);
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (let i = 0; i < 8; i++) {
    v3.set(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y, i & 4 ? box.max.z : box.min.z).project(camera);
    const x = r.left + ((v3.x + 1) / 2) * r.width, y = r.top + ((1 - v3.y) / 2) * r.height;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  return { x0, y0, x1, y1 };
}
function linkPositions() {
  scene.updateMatrixWorld(true);
  const out = {};
  for (const l of plannedRobot.links) { l.getWorldPosition(v3); out[l.name] = [v3.x, v3.y, v3.z]; }
  return out;
}
const hook = { ready: false, t: 0, frame: 0, playing: false, audioTime: null, hasAudio: !!D.audio,
  audioReady: () => audioOk, seek: (t) => { seek(t); }, play, pause, robotBox, linkPositions, markers: D.timeline.markers,
  // What a shift-drag over the strips from a to b does.
  setLoop: (a, b) => { state.loop = [a, b]; $('loop').checked = true; drawLoop(); } };
window.__dancebot = hook;

window.addEventListener('resize', resize);
resize();
const q = new URLSearchParams(location.search);
if (q.has('t')) seek(parseFloat(q.get('t')) || 0);
requestAnimationFrame((now) => { render(now); hook.ready = true; });
