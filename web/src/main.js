// voxrig edit: the page. Draws the object (meshes the server regrows), the skeleton tree over it,
// and drives the session through the API: sliders, limb picking and bending, bulge and pinch,
// undo/redo, keyframes, saves and exports.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import { get, post, bytes, decodeMesh } from './api.js';

const $ = (id) => document.getElementById(id);
const banner = $('banner');
let bannerTimer = 0;
function showError(e) {
  const msg = e && e.message ? e.message : String(e);
  banner.className = '';
  banner.textContent = msg;
  banner.style.display = 'block';
  clearTimeout(bannerTimer);
  bannerTimer = setTimeout(() => { banner.style.display = 'none'; }, 6000);
  editor.errors.push(msg);
}
function showInfo(msg) {
  banner.className = 'info';
  banner.textContent = msg;
  banner.style.display = 'block';
  clearTimeout(bannerTimer);
  bannerTimer = setTimeout(() => { banner.style.display = 'none'; }, 3000);
}
window.addEventListener('error', (e) => showError(e.error || e.message));
window.addEventListener('unhandledrejection', (e) => showError(e.reason));

// What tests and scripts can read and call (the same functions the controls use).
const editor = {
  ready: false, errors: [], state: null, tree: null, selection: { joint: -1, child: -1 },
  timings: { load: 0, skeleton: [], skeletonParts: [], regrow: [], regrowParts: [], frame: [] },
};
window.voxrigEditor = editor;
const t0 = performance.now();

// ---- scene -----------------------------------------------------------------------------------
const view = $('view');
let renderer;
try {
  renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
} catch (e) {
  showError('this browser cannot draw WebGL: ' + e.message);
  throw e;
}
renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
renderer.setClearColor(0x14161a);
view.prepend(renderer.domElement);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(40, 1, 0.1, 1e5);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, renderer.domElement);
controls.enableDamping = false;
scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30261c, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.0);
scene.add(sun);
scene.add(sun.target);

const posedMat = new THREE.MeshStandardMaterial({ color: 0xc9b59a, roughness: 0.55, metalness: 0.0 });
const restMat = new THREE.MeshStandardMaterial({ color: 0x7aa2ff, transparent: true, opacity: 0.13, depthWrite: false });
const posedMesh = new THREE.Mesh(new THREE.BufferGeometry(), posedMat);
const restMesh = new THREE.Mesh(new THREE.BufferGeometry(), restMat);
restMesh.renderOrder = 2;
scene.add(posedMesh, restMesh);

const skeleton = new THREE.Group();
scene.add(skeleton);
// Low-poly balls (20 triangles): a skull's tree has tens of thousands of nodes.
const nodeGeo = new THREE.IcosahedronGeometry(1, 0);
const ringMat = new THREE.MeshBasicMaterial({ color: 0xf2b632, depthTest: false });
const nodeMat = new THREE.MeshBasicMaterial({ color: 0xffffff, depthTest: false });
skeleton.renderOrder = 10;  // drawn over the surfaces, like an armature shown in front
let nodes = null;        // InstancedMesh, one sphere a node
let edges = null;        // LineSegments
let rings = null;        // joint rings
let nodeScale = 1;

const pivot = new THREE.Object3D();
scene.add(pivot);
const gizmo = new TransformControls(camera, renderer.domElement);
gizmo.setMode('rotate');
gizmo.setSpace('world');
gizmo.setSize(0.9);
const gizmoHelper = gizmo.getHelper ? gizmo.getHelper() : gizmo;
scene.add(gizmoHelper);
gizmo.enabled = false;
gizmoHelper.visible = false;

function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  requestRender();
}
window.addEventListener('resize', resize);

let renderQueued = false;
const afterRender = [];
function requestRender() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => {
    renderQueued = false;
    sun.position.copy(camera.position).add(new THREE.Vector3(0, 0, camera.position.distanceTo(controls.target) * 0.5));
    sun.target.position.copy(controls.target);
    const f0 = performance.now();
    renderer.render(scene, camera);
    editor.timings.frame.push(performance.now() - f0);
    if (editor.timings.frame.length > 200) editor.timings.frame.shift();
    const cbs = afterRender.splice(0);
    for (const cb of cbs) cb();
  });
}
/// Resolves once the scene as it is now has been drawn.
function drawn() { return new Promise((r) => { afterRender.push(r); requestRender(); }); }
controls.addEventListener('change', requestRender);
gizmo.addEventListener('change', requestRender);

// Colour by radius (viridis-like ramp).
const ramp = [[0.267, 0.005, 0.329], [0.231, 0.322, 0.545], [0.129, 0.569, 0.553], [0.369, 0.788, 0.384], [0.992, 0.906, 0.145]];
function rampColor(t, out) {
  t = Math.min(1, Math.max(0, t)) * (ramp.length - 1);
  const i = Math.min(ramp.length - 2, Math.floor(t)), f = t - i;
  out.setRGB(ramp[i][0] + f * (ramp[i + 1][0] - ramp[i][0]), ramp[i][1] + f * (ramp[i + 1][1] - ramp[i][1]),
             ramp[i][2] + f * (ramp[i + 1][2] - ramp[i][2]));
  return out;
}

// ---- the tree ----------------------------------------------------------------------------------
let children = [];
let bones = null;
let limbSet = new Set();

function neighbours(i) {
  const n = [...children[i]];
  const p = editor.tree.parent[i];
  if (p >= 0) n.push(p);
  return n;
}

function limbNodes(joint, child) {
  const out = [], seen = new Set([joint]), queue = [child];
  seen.add(child);
  while (queue.length) {
    const n = queue.shift();
    out.push(n);
    for (const m of neighbours(n)) if (!seen.has(m)) { seen.add(m); queue.push(m); }
  }
  return out;
}

function nodePosition(i, out = new THREE.Vector3()) {
  const p = editor.tree.position;
  return out.set(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
}

function colourNodes() {
  if (!nodes) return;
  const t = editor.tree, c = new THREE.Color();
  let rmax = 0;
  for (const r of t.radius_mm) rmax = Math.max(rmax, r);
  for (let i = 0; i < t.nodes; i++) {
    if (i === editor.selection.joint) c.set(0xffffff);
    else if (limbSet.has(i)) c.set(0xff7a45);
    else rampColor(t.radius_mm[i] / (rmax || 1), c);
    nodes.setColorAt(i, c);
  }
  nodes.instanceColor.needsUpdate = true;
}

// The rig's joints by name (a template rig's: pelvis, knee.L, ...): picking one selects its limb.
function listJoints(tree) {
  const list = $('joint-list');
  const names = (tree.joints || []).map((j) => j.name);
  if (list.dataset.names === names.join('\n')) return;
  list.dataset.names = names.join('\n');
  list.innerHTML = '<option value="">–</option>' +
    (tree.joints || []).map((j, k) => `<option value="${k}">${j.name.replace(/[&<>"]/g, '')}</option>`).join('');
}
$('joint-list').onchange = () => {
  const k = $('joint-list').value;
  if (k === '') { clearSelection(); return; }
  const j = editor.tree.joints[Number(k)];
  if (j.head != null && j.child >= 0) selectLimb(j.head, j.child);
  else selectNode(j.node);
};

function drawTree(tree) {
  editor.tree = tree;
  listJoints(tree);
  children = Array.from({ length: tree.nodes }, () => []);
  tree.parent.forEach((p, i) => { if (p >= 0) children[p].push(i); });
  skeleton.clear();
  if (nodes) nodes.dispose();
  nodes = new THREE.InstancedMesh(nodeGeo, nodeMat, tree.nodes);
  nodes.renderOrder = 12;
  const m = new THREE.Matrix4(), v = new THREE.Vector3();
  for (let i = 0; i < tree.nodes; i++) {
    nodePosition(i, v);
    m.makeScale(nodeScale, nodeScale, nodeScale).setPosition(v);
    nodes.setMatrixAt(i, m);
  }
  nodes.setColorAt(0, new THREE.Color());
  skeleton.add(nodes);
  const seg = [];
  for (let i = 0; i < tree.nodes; i++) {
    const p = tree.parent[i];
    if (p < 0) continue;
    seg.push(...nodePosition(i, v).toArray(), ...nodePosition(p, v).toArray());
  }
  const eg = new THREE.BufferGeometry();
  eg.setAttribute('position', new THREE.Float32BufferAttribute(seg, 3));
  edges = new THREE.LineSegments(eg, new THREE.LineBasicMaterial({ color: 0xdde3ea, transparent: true, opacity: 0.55, depthTest: false }));
  edges.renderOrder = 11;
  skeleton.add(edges);
  // The rig's bones, head to tail: what an animator picks. The tree's nodes and edges are shown
  // on demand ("full tree"), always for a plain tree.
  const bseg = [];
  for (const j of tree.joints) if (j.head != null) bseg.push(...nodePosition(j.head, v).toArray(), ...nodePosition(j.node, v).toArray());
  const bg = new THREE.BufferGeometry();
  bg.setAttribute('position', new THREE.Float32BufferAttribute(bseg, 3));
  bones = new THREE.LineSegments(bg, new THREE.LineBasicMaterial({ color: 0x7fd1ff, depthTest: false, linewidth: 2 }));
  bones.renderOrder = 12;
  skeleton.add(bones);
  const full = !tree.rig || $('show-tree').checked;
  nodes.visible = full;
  edges.visible = full;
  // One draw call for all the rings (a skull has thousands of joints), turned to face the eye.
  if (rings) rings.geometry.dispose();
  const ringGeo = new THREE.TorusGeometry(nodeScale * 2.2, nodeScale * 0.28, 4, 20);
  rings = new THREE.InstancedMesh(ringGeo, ringMat, Math.max(1, tree.joints.length));
  rings.count = tree.joints.length;
  rings.renderOrder = 13;
  skeleton.add(rings);
  if (editor.selection.joint >= tree.nodes || editor.selection.child >= tree.nodes) clearSelection(false);
  limbSet = editor.selection.child >= 0 ? new Set(limbNodes(editor.selection.joint, editor.selection.child)) : new Set();
  colourNodes();
  skeleton.visible = $('show-skel').checked;
  orientRings();
  requestRender();
}

function orientRings() {
  if (!rings || !editor.tree) return;
  const m = new THREE.Matrix4(), v = new THREE.Vector3(), one = new THREE.Vector3(1, 1, 1);
  editor.tree.joints.forEach((j, k) => rings.setMatrixAt(k, m.compose(nodePosition(j.node, v), camera.quaternion, one)));
  rings.instanceMatrix.needsUpdate = true;
}
controls.addEventListener('change', orientRings);

function setMesh(mesh, buf) {
  const d = decodeMesh(buf);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(d.positions, 3));
  g.setIndex(new THREE.BufferAttribute(d.index, 1));
  g.computeVertexNormals();
  mesh.geometry.dispose();
  mesh.geometry = g;
  return d;
}

// ---- state and counts ---------------------------------------------------------------------------
const fmt = (n) => Number(n).toLocaleString('en-US');
const rigShown = (s) => s.params && s.params.rig;  // a rig is shown (else no template applies)
function showState(s) {
  editor.state = s;
  $('input').textContent = `${s.input} · ${s.geometry.dims.join('×')} · ${s.metric}`;
  const c = s.counts;
  $('c-object').textContent = fmt(c.object_voxels);
  $('c-skeletal').textContent = fmt(c.skeletal_voxels);
  $('c-missing').textContent = fmt(c.missing);
  $('c-extra').textContent = fmt(c.extra);
  $('c-dice').textContent = c.dice.toFixed(4);
  $('c-posed').textContent = fmt(c.posed_voxels);
  $('c-joints').textContent = `${c.joints == null ? '–' : fmt(c.joints)} · ${fmt(c.pieces)}`;
  $('c-template').textContent = s.template && s.template !== 'none' ? s.template : (rigShown(s) ? "none" : "–");
  $('c-template').title = s.template_note || '';
  const p = s.params;
  for (const id of ['thinness', 'alpha', 'lossless', 'rig']) $(id).disabled = !p.editable;
  for (const id of ['significance', 'bones']) $(id).disabled = !p.editable || !p.rig;
  if (p.max_thinness) $('thinness').max = Math.floor((p.max_thinness - 1e-9) * 100) / 100;
  if (!sliding) {
    $('thinness').value = p.thinness;
    $('alpha').value = p.alpha;
    $('lossless').checked = p.lossless;
    $('rig').checked = p.rig;
    $('significance').value = p.significance;
    $('bones').value = p.bones;
  }
  $('significance-v').textContent = Number(p.significance).toFixed(2);
  $('bones-v').textContent = String(p.bones);
  $('thinness-v').textContent = Number(p.thinness).toFixed(2);
  $('alpha-v').textContent = Number(p.alpha).toFixed(2);
  $('undo').disabled = s.undo === 0;
  $('redo').disabled = s.redo === 0;
  const keys = s.keys;
  const dur = Math.max(2, keys.length ? keys[keys.length - 1] + 1 : 2);
  $('scrub').max = dur;
  $('marks').innerHTML = keys.map((k) => `<i style="left:${(100 * k) / dur}%"></i>`).join('');
  const fpsText = String(Math.round(s.fps * 1000) / 1000);
  if (![...$('fps').options].some((o) => o.value === fpsText)) $('fps').add(new Option(fpsText, fpsText));
  $('fps').value = fpsText;
  $('stats').textContent = `${fmt(c.nodes)} nodes · version ${s.version}`;
}

let meshVersion = -1;
async function refreshTree() {
  drawTree(await get('/api/tree', { which: 'posed' }));
}
async function refreshPosedMesh() {
  const v = editor.state.version;
  const buf = await bytes('/api/mesh', { which: 'posed', v });
  if (v < meshVersion) return;  // an older answer arriving late
  meshVersion = v;
  setMesh(posedMesh, buf);
  requestRender();
}
async function refreshRestMesh() {
  setMesh(restMesh, await bytes('/api/mesh', { which: editor.state.kind === 'volume' ? 'object' : 'rest' }));
  requestRender();
}

// Applies a state the server answered: the counts, then the tree and the regrown surface.
async function applied(s) {
  showState(s);
  await Promise.all([refreshTree(), refreshPosedMesh()]);
  await drawn();
}

// ---- skeleton sliders: only the newest value is sent; one request at a time -----------------------
let sliding = false, inflight = false, pending = null;
async function sendSkeleton(params) {
  if (inflight) { pending = params; return; }
  inflight = true;
  const start = performance.now();
  try {
    const s = await post('/api/skeleton', { ...params, merge: 'skeleton', tree: true });
    const t1 = performance.now();
    clearSelection(false);
    showState(s);
    drawTree(s.tree);
    const t2 = performance.now();
    await drawn();
    const t3 = performance.now();
    editor.timings.skeleton.push(t3 - start);
    editor.timings.skeletonParts.push({ api: t1 - start, tree: t2 - t1, draw: t3 - t2 });
    refreshPosedMesh().catch(showError);
  } catch (e) {
    showError(e);
    showState(await get('/api/state'));
  } finally {
    inflight = false;
    if (pending) { const p = pending; pending = null; sendSkeleton(p); }
  }
}
editor.setSkeleton = (params) => sendSkeleton(params);
editor.idle = () => new Promise((resolve) => {
  const check = () => (!inflight && !pending && !busy ? resolve() : setTimeout(check, 10));
  check();
});
for (const id of ['thinness', 'alpha']) {
  const el = $(id);
  el.addEventListener('pointerdown', () => { sliding = true; });
  el.addEventListener('pointerup', () => { sliding = false; });
  el.addEventListener('input', () => {
    $(`${id}-v`).textContent = Number(el.value).toFixed(2);
    sendSkeleton({ [id]: Number(el.value) });
  });
  el.addEventListener('change', () => { sliding = false; });
}
$('lossless').addEventListener('change', () => sendSkeleton({ lossless: $('lossless').checked }));
$('rig').addEventListener('change', () => sendSkeleton({ rig: $('rig').checked }));
for (const id of ['significance', 'bones']) {
  const el = $(id);
  el.addEventListener('pointerdown', () => { sliding = true; });
  el.addEventListener('pointerup', () => { sliding = false; });
  el.addEventListener('input', () => {
    $(`${id}-v`).textContent = id === 'bones' ? el.value : Number(el.value).toFixed(2);
    sendSkeleton({ [id]: Number(el.value) });
  });
  el.addEventListener('change', () => { sliding = false; });
}

// ---- picking a limb -------------------------------------------------------------------------------
const sel = $('sel');
function clearSelection(redraw = true) {
  editor.selection = { joint: -1, child: -1 };
  limbSet = new Set();
  gizmo.detach();
  gizmo.enabled = false;
  gizmoHelper.visible = false;
  sel.textContent = 'Click a joint, then one of its neighbours to pick the limb.';
  if (redraw) { colourNodes(); requestRender(); }
}

function jointName(i) {
  const j = editor.tree.joints.find((x) => x.node === i);
  return j ? `${j.name}` : `node ${i}`;
}

/// Selects node i: the joint first, then a neighbour of it for the limb (the same as clicking).
function selectNode(i) {
  const s = editor.selection;
  if (s.joint >= 0 && s.child < 0 && neighbours(s.joint).includes(i)) {
    s.child = i;
    limbSet = new Set(limbNodes(s.joint, i));
    nodePosition(s.joint, pivot.position);
    pivot.quaternion.identity();
    gizmo.attach(pivot);
    gizmo.enabled = true;
    gizmoHelper.visible = true;
    sel.innerHTML = `Limb <b>${jointName(s.joint)}</b> → ${i} (${limbSet.size} nodes). Drag the rings to bend it.`;
  } else {
    editor.selection = { joint: i, child: -1 };
    limbSet = new Set();
    gizmo.detach();
    gizmo.enabled = false;
    gizmoHelper.visible = false;
    const r = editor.tree.radius_mm[i];
    sel.innerHTML = `Joint <b>${jointName(i)}</b> (radius ${r.toFixed(2)} mm): now click one of its ${neighbours(i).length} neighbours.`;
  }
  colourNodes();
  requestRender();
}
editor.selectNode = selectNode;

/// The node drawn nearest the pointer (within 10 px; the skeleton is drawn in front of the
/// surfaces), the one nearest the eye among those as near (0.5 px).
function pick(ev) {
  if (!nodes || !skeleton.visible) return -1;
  const r = renderer.domElement.getBoundingClientRect();
  const mx = ev.clientX - r.left, my = ev.clientY - r.top;
  const v = new THREE.Vector3(), cands = [];
  for (let i = 0; i < editor.tree.nodes; i++) {
    nodePosition(i, v).project(camera);
    if (v.z < -1 || v.z > 1) continue;
    const d = Math.hypot((v.x + 1) / 2 * r.width - mx, (1 - v.y) / 2 * r.height - my);
    if (d < 10) cands.push([d, v.z, i]);
  }
  if (!cands.length) return -1;
  const dmin = Math.min(...cands.map((c) => c[0]));
  let best = null;
  for (const c of cands) if (c[0] <= dmin + 0.5 && (!best || c[1] < best[1])) best = c;
  return best[2];
}
let down = null;
renderer.domElement.addEventListener('pointerdown', (e) => { down = { x: e.clientX, y: e.clientY }; });
renderer.domElement.addEventListener('pointerup', (e) => {
  if (!down || gizmo.dragging) return;
  const moved = Math.hypot(e.clientX - down.x, e.clientY - down.y);
  down = null;
  if (moved > 4 || e.button !== 0) return;
  if (gizmo.axis) return;  // a click on the gizmo
  const full = !editor.tree.rig || $('show-tree').checked;
  const i = full ? pick(e) : -1;
  if (i >= 0) return selectNode(i);
  const b = pickBone(e);
  if (b) return selectLimb(b.head, b.child);
  const s = pickSurface(e);
  if (s >= 0) selectNode(s);
});

/// The rig bone drawn nearest the pointer (within 8 px of its segment): {head, child}.
function pickBone(ev) {
  if (!editor.tree || !skeleton.visible) return null;
  const r = renderer.domElement.getBoundingClientRect();
  const mx = ev.clientX - r.left, my = ev.clientY - r.top;
  const a = new THREE.Vector3(), b = new THREE.Vector3();
  let best = null;
  for (const j of editor.tree.joints) {
    if (j.head == null || j.child < 0) continue;
    nodePosition(j.head, a).project(camera);
    nodePosition(j.node, b).project(camera);
    const ax = (a.x + 1) / 2 * r.width, ay = (1 - a.y) / 2 * r.height, bx = (b.x + 1) / 2 * r.width, by = (1 - b.y) / 2 * r.height;
    const dx = bx - ax, dy = by - ay, L2 = dx * dx + dy * dy;
    const t = L2 > 0 ? Math.max(0, Math.min(1, ((mx - ax) * dx + (my - ay) * dy) / L2)) : 0;
    const d = Math.hypot(ax + t * dx - mx, ay + t * dy - my);
    if (d < 8 && (!best || d < best.d)) best = { d, head: j.head, child: j.child };
  }
  return best;
}

/// A click on the surface: the tree node nearest the point it hits becomes the joint (a pose that
/// turns there makes it one).
function pickSurface(ev) {
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  const hit = ray.intersectObject(posedMesh, false)[0];
  if (!hit) return -1;
  let best = -1, dbest = Infinity;
  const v = new THREE.Vector3();
  for (let i = 0; i < editor.tree.nodes; i++) {
    const d = nodePosition(i, v).distanceToSquared(hit.point);
    if (d < dbest) dbest = d, best = i;
  }
  return best;
}

/// Selects the limb from joint node `joint` through its neighbour `child` at once.
function selectLimb(joint, child) {
  editor.selection = { joint, child: -1 };
  selectNode(child);
}
editor.selectLimb = selectLimb;

// ---- bending: the gizmo's rotation is sent as the limb's rotation ---------------------------------
/// A turn d in posed world axes at joint node `joint`, as a turn in the frame of the joint's own
/// (parent) bone: R^-1 d R, with R that bone's posed rotation (the joint node's).
function localTurn(joint, d) {
  const q = editor.tree.rotation;
  if (!q) return d.clone();
  const R = new THREE.Quaternion(q[4 * joint + 1], q[4 * joint + 2], q[4 * joint + 3], q[4 * joint]).normalize();
  return R.clone().invert().multiply(d).multiply(R);
}
function limbRotation(joint, child) {
  const r = (editor.state.pose.rotations || []).find((x) => x.joint === joint && x.child === child);
  if (!r) return new THREE.Quaternion();
  if (r.quaternion) return new THREE.Quaternion(r.quaternion[1], r.quaternion[2], r.quaternion[3], r.quaternion[0]).normalize();
  if (r.axis) return new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(...r.axis).normalize(), (r.angle * Math.PI) / 180);
  return new THREE.Quaternion();
}

let busy = false, dragId = 0, dragStart = null, dragRest = null, lastEditMs = Infinity, dragSending = false;

/// Sets the limb (joint, child) to rotation q (THREE.Quaternion); resolves when the regrown surface
/// is drawn. `merge` makes a drag one undo step.
async function rotateLimb(joint, child, q, merge = '') {
  const start = performance.now();
  busy = true;
  try {
    const rot = q.axis ? { axis: q.axis, angle: q.angle } : { quaternion: [q.w, q.x, q.y, q.z] };
    const s = await post('/api/edit', { op: 'rotate', joint, child, ...rot, merge, tree: true });
    const t1 = performance.now();
    showState(s);
    drawTree(s.tree);
    const t2 = performance.now();
    await refreshPosedMesh();
    const t3 = performance.now();
    await drawn();
    lastEditMs = performance.now() - start;
    editor.timings.regrowParts.push({ api: t1 - start, tree: t2 - t1, mesh: t3 - t2, draw: performance.now() - t3 });
    editor.timings.regrow.push(lastEditMs);
    return s;
  } finally {
    busy = false;
  }
}
editor.rotateLimb = rotateLimb;
/// Rotates the selected limb by `angle` degrees about `axis` (rest world axes) on top of its
/// rotation: what one drag of the gizmo does.
editor.rotateSelected = async (axis, angle) => {
  const { joint, child } = editor.selection;
  if (joint < 0 || child < 0) throw new Error('select a joint and a neighbour first');
  const old = limbRotation(joint, child);
  if (Math.abs(old.w) > 1 - 1e-15) return rotateLimb(joint, child, { axis, angle }, `api-${++dragId}`);  // as given
  const d = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(...axis).normalize(), (angle * Math.PI) / 180);
  return rotateLimb(joint, child, d.multiply(old), `api-${++dragId}`);
};

gizmo.addEventListener('dragging-changed', async (e) => {
  controls.enabled = !e.value;
  const { joint, child } = editor.selection;
  if (e.value) {
    dragId++;
    dragStart = limbRotation(joint, child);
    dragRest = { positions: Float32Array.from(editor.tree.position) };
    pivot.quaternion.identity();
    return;
  }
  // Released: the final rotation, regrown and drawn. The gizmo turns in the posed world; the
  // limb's rotation is local to its parent's frame, so the turn is taken into that frame.
  const q = localTurn(joint, pivot.quaternion).multiply(dragStart);
  pivot.quaternion.identity();
  try {
    while (dragSending) await new Promise((r) => setTimeout(r, 5));
    await rotateLimb(joint, child, q, `drag-${dragId}`);
  } catch (err) {
    showError(err);
    await applied(await get('/api/state'));
  }
});
gizmo.addEventListener('objectChange', () => {
  const { joint, child } = editor.selection;
  if (joint < 0 || child < 0 || !dragRest) return;
  // Preview: the limb's nodes turn about the joint at once ...
  const pos = editor.tree.position, rest = dragRest.positions, J = new THREE.Vector3(rest[3 * joint], rest[3 * joint + 1], rest[3 * joint + 2]);
  const v = new THREE.Vector3(), m = new THREE.Matrix4();
  for (const i of limbSet) {
    v.set(rest[3 * i], rest[3 * i + 1], rest[3 * i + 2]).sub(J).applyQuaternion(pivot.quaternion).add(J);
    pos[3 * i] = v.x; pos[3 * i + 1] = v.y; pos[3 * i + 2] = v.z;
    m.makeScale(nodeScale, nodeScale, nodeScale).setPosition(v);
    nodes.setMatrixAt(i, m);
  }
  nodes.instanceMatrix.needsUpdate = true;
  // ... and the volume regrows while dragging when the server keeps up.
  if (!dragSending && lastEditMs < 150) {
    dragSending = true;
    const q = localTurn(joint, pivot.quaternion).multiply(dragStart);
    post('/api/edit', { op: 'rotate', joint, child, quaternion: [q.w, q.x, q.y, q.z], merge: `drag-${dragId}` })
      .then((s) => { showState(s); return refreshPosedMesh(); })
      .catch(showError)
      .finally(() => { dragSending = false; });
  }
});

// ---- bulge / pinch, undo / redo, clear -----------------------------------------------------------
async function scaleSelected(factor) {
  const i = editor.selection.joint;
  if (i < 0) { showInfo('select a node first (click it)'); return; }
  const falloff = Math.max(2, 2.5 * editor.tree.radius_mm[i]);
  try {
    busy = true;
    await applied(await post('/api/edit', { op: 'scale_radius', node: i, factor, falloff, merge: `scale-${i}` }));
  } catch (e) { showError(e); } finally { busy = false; }
}
$('bulge').onclick = () => scaleSelected(1.1);
$('pinch').onclick = () => scaleSelected(1 / 1.1);
renderer.domElement.addEventListener('wheel', (e) => {
  if (!e.shiftKey || editor.selection.joint < 0) return;
  e.preventDefault();
  e.stopImmediatePropagation();
  scaleSelected(e.deltaY < 0 ? 1.05 : 1 / 1.05);
}, { capture: true, passive: false });

async function history(which) {
  try {
    busy = true;
    await applied(await post(`/api/${which}`));
  } catch (e) { showError(e); } finally { busy = false; }
}
editor.undo = () => history('undo');
editor.redo = () => history('redo');
$('undo').onclick = editor.undo;
$('redo').onclick = editor.redo;
$('clear').onclick = async () => {
  try { await applied(await post('/api/edit', { op: 'clear_pose' })); } catch (e) { showError(e); }
};
$('show-rest').onchange = () => { restMesh.visible = $('show-rest').checked; requestRender(); };
$('show-skel').onchange = () => { skeleton.visible = $('show-skel').checked; requestRender(); };
$('show-tree').onchange = () => { if (editor.tree) drawTree(editor.tree); };

// ---- keyframes -------------------------------------------------------------------------------------
const scrub = $('scrub');
let playing = false;
function time() { return Number(scrub.value); }
async function showFrame(t) {
  $('time').textContent = `${t.toFixed(2)} s`;
  if (!editor.state.keys.length) return;
  const key = editor.state.keys.find((k) => Math.abs(k - t) < 1e-6);
  if (key !== undefined && !playing) {
    await applied(await post('/api/keys', { op: 'goto', time: key }));
    return;
  }
  const [tree, buf] = await Promise.all([get('/api/tree', { time: t }), bytes('/api/mesh', { which: 'frame', time: t })]);
  drawTree(tree);
  setMesh(posedMesh, buf);
  await drawn();
}
let scrubbing = false, scrubNext = null;
scrub.addEventListener('input', async () => {
  // Snap to a key within 2 % of the strip.
  const keys = editor.state.keys, span = Number(scrub.max);
  for (const k of keys) if (Math.abs(k - time()) < span * 0.02) scrub.value = k;
  if (scrubbing) { scrubNext = time(); return; }
  scrubbing = true;
  try {
    let t = time();
    for (;;) {
      await showFrame(t);
      if (scrubNext === null) break;
      t = scrubNext; scrubNext = null;
    }
  } catch (e) { showError(e); } finally { scrubbing = false; }
});
editor.setKey = async (t = time()) => {
  const s = await post('/api/keys', { op: 'set', time: t });
  showState(s);
  return s;
};
$('key').onclick = () => editor.setKey().catch(showError);
$('delkey').onclick = async () => {
  try { showState(await post('/api/keys', { op: 'delete', time: time() })); } catch (e) { showError(e); }
};
$('fps').onchange = async () => {
  try { showState(await post('/api/keys', { op: 'fps', fps: Number($('fps').value) })); } catch (e) { showError(e); }
};
async function play() {
  if (playing) { playing = false; $('play').textContent = 'Play'; return; }
  if (!editor.state.keys.length) { showInfo('set a key first (K)'); return; }
  playing = true;
  $('play').textContent = 'Stop';
  const end = editor.state.keys[editor.state.keys.length - 1];
  const fps = editor.state.fps;
  const startWall = performance.now(), startT = time() >= end ? 0 : time();
  try {
    while (playing) {
      let t = startT + (performance.now() - startWall) / 1000;
      if (t > end) t = end;
      t = Math.round(t * fps) / fps;
      scrub.value = t;
      await showFrame(t);
      if (t >= end) break;
    }
  } catch (e) { showError(e); }
  playing = false;
  $('play').textContent = 'Play';
}
$('play').onclick = play;

// ---- files and exports -------------------------------------------------------------------------------
function baseName() {
  const n = $('name').value.trim() || 'edit';
  return n.replace(/\.(json|bvh|glb|mp4)$/i, '');
}
editor.save = async (what, file) => post('/api/save', { what, file });
$('save-pose').onclick = async () => {
  try { const r = await editor.save('pose', `${baseName()}_pose.json`); showInfo(`saved ${r.path}`); } catch (e) { showError(e); }
};
$('save-anim').onclick = async () => {
  try { const r = await editor.save('animation', `${baseName()}_anim.json`); showInfo(`saved ${r.path}`); } catch (e) { showError(e); }
};
editor.load = async (what, file) => applied(await post('/api/load', { what, file }));
$('load-pose').onclick = async () => {
  try { await editor.load('pose', `${baseName()}_pose.json`); showInfo('pose loaded'); } catch (e) { showError(e); }
};
// NAME_anim.json (the editor's own), or a clip named with its extension: a BVH or glb written for
// this rig, or a BVH of another skeleton, retargeted onto the rig by its joints' names; a clip plays.
$('load-anim').onclick = async () => {
  const n = $('name').value.trim();
  const clip = /\.(bvh|glb|gltf)$/i.test(n);
  try {
    const s = await post('/api/load', { what: 'animation', file: clip ? n : `${baseName()}_anim.json` });
    await applied(s);
    const r = s.retarget;
    showInfo(r ? `${n}: ${s.keys.length} frames, retargeted by the ${r.map} names (${r.skipped.length} clip joints skipped)`
      : `${clip ? n : 'animation'} loaded: ${s.keys.length} keys`);
    if (clip && s.keys.length > 1 && !playing) { scrub.value = 0; play(); }
  } catch (e) { showError(e); }
};
editor.exportAs = async (format, file) => {
  const bar = $('job'), text = $('jobtext');
  bar.style.display = 'block';
  let j = await post('/api/export', { format, file });
  while (j.state === 'running') {
    bar.firstElementChild.style.width = `${Math.round(100 * j.fraction)}%`;
    text.textContent = `${format}: ${j.stage} ${Math.round(100 * j.fraction)}%`;
    await new Promise((r) => setTimeout(r, 200));
    j = await get(`/api/jobs/${j.job}`);
  }
  bar.firstElementChild.style.width = '100%';
  if (j.state === 'failed') { text.textContent = `${format}: failed`; throw new Error(j.error); }
  text.textContent = `${format}: wrote ${j.output}`;
  return j;
};
$('export').onclick = async () => {
  const f = $('format').value;
  const file = f === 'vdb' ? `${baseName()}_frames` : `${baseName()}.${f}`;
  try { await editor.exportAs(f, file); } catch (e) { showError(e); }
};

// ---- keyboard --------------------------------------------------------------------------------------
const help = $('help');
window.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement && e.target.type === 'text') return;
  const k = e.key;
  if ((e.ctrlKey || e.metaKey) && k.toLowerCase() === 'z') { e.preventDefault(); e.shiftKey ? editor.redo() : editor.undo(); return; }
  if ((e.ctrlKey || e.metaKey) && k.toLowerCase() === 'y') { e.preventDefault(); editor.redo(); return; }
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  if (k === '?') help.style.display = help.style.display === 'flex' ? 'none' : 'flex';
  else if (k === 'Escape') { help.style.display = 'none'; clearSelection(); }
  else if (k === 'k' || k === 'K') editor.setKey().catch(showError);
  else if (k === ' ') { e.preventDefault(); play(); }
  else if (k === 'b' || k === 'B') scaleSelected(1.1);
  else if (k === 'p' || k === 'P') scaleSelected(1 / 1.1);
  else if (k === 'f' || k === 'F') frameObject();
});
help.addEventListener('click', () => { help.style.display = 'none'; });

// ---- start -----------------------------------------------------------------------------------------
let box = null;
let viewDir = new THREE.Vector3(0.55, -1.0, 0.6);
function frameObject() {
  if (!box) return;
  const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
  controls.target.copy(c);
  camera.position.copy(c).add(viewDir.clone().normalize().multiplyScalar(size * 1.25));
  camera.near = size / 100;
  camera.far = size * 20;
  camera.updateProjectionMatrix();
  controls.update();
  orientRings();
  requestRender();
}
/// Looks at the object from direction [x, y, z] (world axes).
editor.setView = (dir) => { viewDir = new THREE.Vector3(...dir); frameObject(); return drawn(); };
/// Screen position (CSS pixels in the page) of a world point or a node.
editor.project = (p) => {
  const v = Array.isArray(p) ? new THREE.Vector3(...p) : nodePosition(p);
  v.project(camera);
  const r = renderer.domElement.getBoundingClientRect();
  return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height };
};
editor.objectCentre = () => (box ? box.getCenter(new THREE.Vector3()).toArray() : null);

async function start() {
  resize();
  const s = await get('/api/state');
  showState(s);
  const [tree, objBuf] = await Promise.all([get('/api/tree', { which: 'posed' }), bytes('/api/mesh', { which: s.kind === 'volume' ? 'object' : 'rest' })]);
  const d = setMesh(restMesh, objBuf);
  box = new THREE.Box3(new THREE.Vector3(...d.lo), new THREE.Vector3(...d.hi));
  const g = s.geometry.spacing;
  nodeScale = 0.45 * Math.max(Math.min(g[0], g[1], g[2]), box.getSize(new THREE.Vector3()).length() / 300);
  drawTree(tree);
  frameObject();
  await refreshPosedMesh();
  await drawn();
  editor.timings.load = performance.now() - t0;
  editor.ready = true;
  $('busy').textContent = '';
}
$('busy').textContent = 'loading…';
start().catch((e) => { showError(e); $('busy').textContent = 'could not load the session'; });
