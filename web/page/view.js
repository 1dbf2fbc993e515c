// The KABouM 3D view: the scene from /api/scene (robots' links with their collision meshes and
// convex pieces, objects, statics, regions, locations), the plan tree from /api/plan, a step's
// motion from /api/step (animated through its waypoints) and its bounding swept volume from
// /api/swept. A .glb opened in the panel (`kaboum scenario run DIR --gltf out.glb`) replaces the
// drawn scene with its own, one animation per plan branch to play. window.kaboumView is the
// page's hook for scripts and tests (see its fields).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { ConvexGeometry } from 'three/addons/geometries/ConvexGeometry.js';
import { CSS2DRenderer, CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const moduleStart = performance.now();
const viewport = document.getElementById('viewport');
const statusLine = document.getElementById('status');

const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(window.devicePixelRatio);
viewport.appendChild(renderer.domElement);
const rendererMade = performance.now();
const labelRenderer = new CSS2DRenderer();
labelRenderer.domElement.style.position = 'absolute';
labelRenderer.domElement.style.top = '0';
labelRenderer.domElement.style.pointerEvents = 'none';
viewport.appendChild(labelRenderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf8f8f8);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
camera.up.set(0, 0, 1);  // the scenes are z-up
camera.position.set(2.4, 1.6, 1.6);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0.4, 0, 0.2);
controls.update();
scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(2, 1, 4);
scene.add(sun);
const grid = new THREE.GridHelper(4, 40, 0xbbbbbb, 0xdddddd);
grid.rotation.x = Math.PI / 2;
scene.add(grid);
scene.add(new THREE.AxesHelper(0.3));

function resize() {
  const w = viewport.clientWidth, h = viewport.clientHeight;
  renderer.setSize(w, h);
  labelRenderer.setSize(w, h);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();

// --- helpers -------------------------------------------------------------------------------
function setPose(object, pose) {
  object.position.set(pose.p[0], pose.p[1], pose.p[2]);
  object.quaternion.set(pose.q[0], pose.q[1], pose.q[2], pose.q[3]);
}
function points(flat) {
  const out = [];
  for (let i = 0; i + 2 < flat.length; i += 3) out.push(new THREE.Vector3(flat[i], flat[i + 1], flat[i + 2]));
  return out;
}
function meshGeometry(mesh) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(mesh.vertices, 3));
  g.setIndex(mesh.triangles);
  g.computeVertexNormals();
  return g;
}
const palette = [0xe6194b, 0x3cb44b, 0x4363d8, 0xf58231, 0x911eb4, 0x46f0f0, 0xf032e6, 0xbcf60c, 0x008080, 0x9a6324];
function pieceColour(i) { return palette[i % palette.length]; }
// A convex piece: the hull of its vertices, named, coloured by its index.
function pieceMesh(name, flat, index, kind = 'piece') {
  let geometry;
  try { geometry = new ConvexGeometry(points(flat)); } catch (e) { geometry = new THREE.BufferGeometry(); }
  const material = new THREE.MeshLambertMaterial({ color: pieceColour(index), transparent: true, opacity: 0.45,
                                                    depthWrite: false });
  const mesh = new THREE.Mesh(geometry, material);
  mesh.name = name;
  mesh.userData.kind = kind;
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 20),
                                       new THREE.LineBasicMaterial({ color: pieceColour(index) }));
  mesh.add(edges);
  return mesh;
}
function label(text) {
  const div = document.createElement('div');
  div.className = 'label';
  div.textContent = text;
  const object = new CSS2DObject(div);
  object.userData.kind = 'label';
  return object;
}

// --- the scene ------------------------------------------------------------------------------
const state = {
  sceneData: null, planData: null, robots: new Map(), objects: new Map(), pieces: [], meshes: [],
  joints: {}, selected: null, swept: null, sweptNode: null, animating: false, lastTrace: null,
};
const labelsGroup = new THREE.Group();
scene.add(labelsGroup);

function bodyGroup(name, kind, data, colour) {
  const group = new THREE.Group();
  group.name = name;
  group.userData.kind = kind;
  setPose(group, data.pose);
  const body = new THREE.Mesh(meshGeometry(data.mesh), new THREE.MeshLambertMaterial({ color: colour }));
  body.name = name + '/mesh';
  body.userData.kind = 'mesh';
  group.add(body);
  state.meshes.push(body);
  const pieces = new THREE.Group();
  pieces.name = name + '/pieces';
  pieces.userData.kind = 'pieces';
  data.pieces.forEach((p, i) => {
    const m = pieceMesh(p.name, p.vertices, i);
    pieces.add(m);
    state.pieces.push(m);
  });
  group.add(pieces);
  return group;
}

function buildScene(data) {
  for (const r of data.robots) {
    const robot = new THREE.Group();
    robot.name = r.name;
    robot.userData.kind = 'robot';
    const links = [];
    for (const l of r.links) {
      const link = bodyGroup(r.name + '/' + l.name, 'link', l, 0x9aa4b0);
      link.userData.link = l.name;
      robot.add(link);
      links.push(link);
    }
    scene.add(robot);
    const tag = label(r.name);
    tag.position.set(r.base.p[0], r.base.p[1], r.base.p[2] - 0.05);
    labelsGroup.add(tag);
    state.robots.set(r.name, { data: r, group: robot, links });
    state.joints[r.name] = r.home.slice();
  }
  for (const o of data.objects) {
    const g = bodyGroup(o.name, 'object', o, 0x2e8b57);
    const tag = label(o.name);
    tag.position.set(0, 0, 0.14);
    g.add(tag);
    scene.add(g);
    state.objects.set(o.name, g);
  }
  for (const s of data.statics) {
    const g = bodyGroup(s.name, 'static', s, 0xc8a070);
    g.children[0].material.transparent = true;
    g.children[0].material.opacity = 0.85;
    scene.add(g);
  }
  for (const region of data.regions) {
    const box = new THREE.BoxGeometry(region.size[0], region.size[1], region.size[2]);
    const g = new THREE.Mesh(box, new THREE.MeshBasicMaterial({ color: 0x3070ff, transparent: true, opacity: 0.12,
                                                                depthWrite: false }));
    g.add(new THREE.LineSegments(new THREE.EdgesGeometry(box), new THREE.LineBasicMaterial({ color: 0x3070ff })));
    g.name = region.name;
    g.userData.kind = 'region';
    setPose(g, region.pose);
    const tag = label(region.name);
    tag.position.set(0, 0, region.size[2] / 2 + 0.03);
    g.add(tag);
    scene.add(g);
  }
  for (const l of data.locations) {
    const g = new THREE.Group();
    g.name = l.name;
    g.userData.kind = 'location';
    setPose(g, l.pose);
    const cross = new THREE.BufferGeometry().setFromPoints([
      new THREE.Vector3(-0.03, 0, 0), new THREE.Vector3(0.03, 0, 0),
      new THREE.Vector3(0, -0.03, 0), new THREE.Vector3(0, 0.03, 0)]);
    g.add(new THREE.LineSegments(cross, new THREE.LineBasicMaterial({ color: 0x000000 })));
    const tag = label(l.name);
    tag.position.set(0, 0, -0.04);
    g.add(tag);
    scene.add(g);
  }
  setPieces(false);
}

function setPieces(on) {
  invalidate();
  for (const p of state.pieces) p.visible = on;
  document.getElementById('show-pieces').checked = on;
}
function setMeshes(on) {
  invalidate();
  for (const m of state.meshes) m.visible = on;
  document.getElementById('show-meshes').checked = on;
}
function setLabels(on) {
  invalidate();
  scene.traverse((o) => { if (o.userData.kind === 'label') o.visible = on; });
  document.getElementById('show-labels').checked = on;
}

// --- the plan tree ----------------------------------------------------------------------------
const planItems = new Map();  // node id -> [span]
function renderPlan(plan) {
  const root = document.getElementById('plan');
  if (!plan.available) { root.textContent = 'no plan: ' + plan.reason; return; }
  const summaryLine = document.createElement('div');
  summaryLine.textContent = `${plan.actions} actions, ${plan.branches} branches` +
                            (plan.replay_valid ? ', replay valid' : ', replay: ' + plan.replay_error);
  root.appendChild(summaryLine);
  const nodes = plan.nodes;
  const list = (id) => {
    const ul = document.createElement('ul');
    let cur = id;
    while (cur !== undefined && cur !== null) {
      const n = nodes[cur];
      const li = document.createElement('li');
      const span = document.createElement('span');
      span.textContent = n.text;
      span.className = n.kind + (n.motions ? ' moving' : '');
      span.dataset.node = n.id;
      if (!planItems.has(n.id)) planItems.set(n.id, []);
      planItems.get(n.id).push(span);
      if (n.kind === 'action') span.addEventListener('click', () => selectStep(n.id));
      li.appendChild(span);
      ul.appendChild(li);
      if (n.kind === 'action') { cur = n.next; continue; }
      if (n.kind === 'branch') {
        for (const e of n.branches) {
          const bi = document.createElement('li');
          const o = document.createElement('span');
          o.className = 'outcome';
          o.textContent = '= ' + e.outcome;
          bi.appendChild(o);
          bi.appendChild(list(e.node));
          ul.appendChild(bi);
        }
      }
      break;
    }
    return ul;
  };
  root.appendChild(list(plan.root));
}

async function fetchJson(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(url + ': ' + r.status + ' ' + (await r.text()));
  return r.json();
}

// --- steps: animation and swept volume ----------------------------------------------------------
const stepCache = new Map();
async function stepData(node) {
  if (!stepCache.has(node)) stepCache.set(node, await fetchJson('/api/step?node=' + node));
  return stepCache.get(node);
}

function applyPoses(robot, poses) {
  poses.forEach((pose, i) => setPose(robot.links[i], pose));
}
const tmpA = new THREE.Quaternion(), tmpB = new THREE.Quaternion();
function blendPose(object, a, b, f) {
  object.position.set(a.p[0] + (b.p[0] - a.p[0]) * f, a.p[1] + (b.p[1] - a.p[1]) * f, a.p[2] + (b.p[2] - a.p[2]) * f);
  tmpA.set(a.q[0], a.q[1], a.q[2], a.q[3]);
  tmpB.set(b.q[0], b.q[1], b.q[2], b.q[3]);
  object.quaternion.slerpQuaternions(tmpA, tmpB, f);
}

// Sets motion m at path parameter s (waypoint index + fraction): joints interpolated linearly,
// link poses blended between the waypoints' exact poses, the held object with them.
function setMotionAt(m, s) {
  const robot = state.robots.get(m.robot);
  const last = m.waypoints.length - 1;
  const i = Math.min(Math.floor(s), Math.max(last - 1, 0));
  const f = last === 0 ? 0 : Math.min(Math.max(s - i, 0), 1);
  const j = Math.min(i + 1, last);
  const qa = m.waypoints[i], qb = m.waypoints[j];
  state.joints[m.robot] = f === 1 ? qb.slice() : f === 0 ? qa.slice() : qa.map((v, k) => v + (qb[k] - v) * f);
  m.links[i].forEach((pose, k) => blendPose(robot.links[k], pose, m.links[j][k], f));
  invalidate();
  const held = m.held[f < 1 ? i : j];
  if (held && held.object && state.objects.has(held.object)) {
    const a = m.held[i] || held, b = m.held[j] || held;
    blendPose(state.objects.get(held.object), a.pose, b.pose, f);
  }
  return { segment: i, fraction: f, q: state.joints[m.robot].slice() };
}

// Animates step `node` through every waypoint of its motions (seconds per waypoint:
// options.secondsPerWaypoint, default 0.03); resolves with a trace of the samples shown.
async function playStep(node, options = {}) {
  const step = await stepData(node);
  const perWaypoint = options.secondsPerWaypoint ?? 0.03;
  const trace = [];
  state.animating = true;
  for (let k = 0; k < step.motions.length; ++k) {
    const m = step.motions[k];
    const span = Math.max(m.waypoints.length - 1, 0);
    const duration = span * perWaypoint * 1000;
    const t0 = performance.now();
    await new Promise((resolve) => {
      const frame = () => {
        const t = performance.now() - t0;
        const s = duration > 0 ? Math.min(t / duration, 1) * span : span;
        trace.push({ motion: k, s, ...setMotionAt(m, s) });
        if (s >= span) { resolve(); return; }
        requestAnimationFrame(frame);
      };
      frame();
    });
    // The end is the last waypoint exactly (joints and link poses as computed).
    state.joints[m.robot] = m.waypoints[span].slice();
    applyPoses(state.robots.get(m.robot), m.links[span]);
  }
  state.animating = false;
  state.lastTrace = trace;
  return { node, action: step.action, samples: trace.length, trace };
}

// The swept volume of step `node`: its convex pieces (the hull of each piece's polytope at
// both ends), merged into one mesh per link (coloured by link) so it draws in a few calls;
// each mesh lists its pieces' names (userData.pieces). Resolves with the number of pieces.
async function showSwept(node) {
  invalidate();
  if (state.swept) { scene.remove(state.swept); state.swept = null; state.sweptNode = null; }
  if (node === null || node === undefined) return 0;
  const data = await fetchJson('/api/swept?node=' + node);
  const group = new THREE.Group();
  group.name = 'swept/' + node;
  group.userData.kind = 'swept';
  const byLink = new Map();
  for (const p of data.pieces) {
    const key = p.robot + '/' + p.link;
    if (!byLink.has(key)) byLink.set(key, []);
    byLink.get(key).push(p);
  }
  let index = 0;
  for (const [key, pieces] of byLink) {
    const positions = [], normals = [];
    for (const p of pieces) {
      try {
        const g = new ConvexGeometry(points(p.vertices));
        positions.push(...g.getAttribute('position').array);
        normals.push(...g.getAttribute('normal').array);
        g.dispose();
      } catch (e) { /* a degenerate piece draws nothing; its name is still listed */ }
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    geometry.setAttribute('normal', new THREE.Float32BufferAttribute(normals, 3));
    const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({
      color: pieceColour(index++), transparent: true, opacity: 0.35, depthWrite: false }));
    mesh.name = 'swept/' + node + '/' + key;
    mesh.userData.kind = 'swept-link';
    mesh.userData.pieces = pieces.map((p) => p.name);
    group.add(mesh);
  }
  scene.add(group);
  state.swept = group;
  state.sweptNode = node;
  document.getElementById('show-swept').checked = true;
  return data.pieces.length;
}

async function selectStep(node) {
  for (const spans of planItems.values()) spans.forEach((s) => s.classList.remove('selected'));
  (planItems.get(node) || []).forEach((s) => s.classList.add('selected'));
  state.selected = node;
  const n = state.planData.nodes[node];
  statusLine.textContent = 'step ' + node + ': ' + n.text;
  if (!n.motions) return null;
  if (document.getElementById('show-swept').checked) await showSwept(node);
  return playStep(node);
}

// --- a glTF export ------------------------------------------------------------------------------
// The file's scene goes under a group turning glTF's y-up back to the page's z-up; the drawn
// scene is hidden while it shows. Its nodes keep their glTF names in userData.name
// ("robot/link"; three.js sanitises Object3D.name).
const gltf = { root: null, clips: [], mixer: null, action: null, playing: false, clock: new THREE.Clock(), loaded: null };
function sceneParts() {
  return scene.children.filter((o) => ['robot', 'object', 'static', 'region', 'location', 'swept'].includes(o.userData.kind));
}
async function loadGltf(buffer, name = 'glb') {
  const parsed = await new GLTFLoader().parseAsync(buffer, '');
  invalidate();
  if (gltf.root) scene.remove(gltf.root);
  const root = new THREE.Group();
  root.name = 'gltf';
  root.userData.kind = 'gltf';
  root.rotation.x = Math.PI / 2;
  root.add(parsed.scene);
  scene.add(root);
  for (const o of sceneParts()) o.visible = false;
  labelsGroup.visible = false;
  gltf.root = root;
  gltf.clips = parsed.animations;
  gltf.mixer = new THREE.AnimationMixer(parsed.scene);
  gltf.action = null;
  const select = document.getElementById('gltf-animation');
  select.replaceChildren(...gltf.clips.map((c, i) => {
    const option = document.createElement('option');
    option.value = i;
    option.textContent = c.name;
    return option;
  }));
  select.disabled = gltf.clips.length === 0;
  document.getElementById('gltf-play').disabled = gltf.clips.length === 0;
  statusLine.textContent = `${name}: ${gltf.clips.length} animations`;
  return gltfSummary();
}
function gltfSummary() {
  if (!gltf.root) return null;
  const nodes = [];
  gltf.root.traverse((o) => { if (o.userData.name) nodes.push(o.userData.name); });
  return { nodes, animations: gltf.clips.map((c) => ({ name: c.name, duration: c.duration, tracks: c.tracks.length })) };
}
function gltfSelect(index) {
  gltf.mixer.stopAllAction();
  gltf.action = gltf.mixer.clipAction(gltf.clips[index]);
  gltf.action.setLoop(THREE.LoopOnce, 1);
  gltf.action.clampWhenFinished = true;
  gltf.action.play();
  return gltf.action;
}
// Sets animation `index` at time t (s) and returns the world poses (page frame) of the
// glTF's nodes by their glTF names.
function gltfPosesAt(index, t) {
  gltf.playing = false;
  gltfSelect(index);
  gltf.mixer.setTime(t);
  invalidate();
  scene.updateMatrixWorld(true);
  const poses = {};
  gltf.root.traverse((o) => {
    if (!o.userData.name) return;
    const p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
    o.matrixWorld.decompose(p, q, s);
    poses[o.userData.name] = { p: [p.x, p.y, p.z], q: [q.x, q.y, q.z, q.w] };
  });
  return poses;
}
function gltfPlay(index) {
  gltfSelect(index);
  gltf.clock.getDelta();
  gltf.playing = true;
}
document.getElementById('open-gltf').addEventListener('change', (e) => {
  const file = e.target.files[0];
  if (!file) return;
  gltf.loaded = file.arrayBuffer().then((b) => loadGltf(b, file.name)).catch((err) => {
    statusLine.textContent = 'error: ' + file.name + ': ' + err.message;
    throw err;
  });
});
document.getElementById('gltf-play').addEventListener('click', () =>
  gltfPlay(Number(document.getElementById('gltf-animation').value)));

// --- the hook -----------------------------------------------------------------------------------
function summary() {
  const robots = [];
  for (const [name, r] of state.robots) {
    const pieces = [];
    r.group.traverse((o) => { if (o.userData.kind === 'piece') pieces.push(o.name); });
    robots.push({ name, links: r.links.map((l) => l.userData.link), pieces, joints: state.joints[name].slice() });
  }
  const named = (kind) => {
    const out = [];
    scene.traverse((o) => {
      if (o.userData.kind !== kind) return;
      const pieces = [];
      o.traverse((c) => { if (c.userData.kind === 'piece') pieces.push(c.name); });
      out.push({ name: o.name, pieces });
    });
    return out;
  };
  let sweptPieces = 0;
  if (state.swept) state.swept.traverse((o) => { if (o.userData.kind === 'swept-link') sweptPieces += o.userData.pieces.length; });
  return {
    scene: state.sceneData ? state.sceneData.name : null,
    robots, objects: named('object'), statics: named('static'),
    regions: named('region').map((r) => r.name), locations: named('location').map((l) => l.name),
    piecesVisible: state.pieces.length > 0 && state.pieces.every((p) => p.visible),
    swept: { node: state.sweptNode, pieces: sweptPieces },
    plan: state.planData && state.planData.available
      ? { actions: state.planData.actions, branches: state.planData.branches, nodes: state.planData.nodes.length }
      : null,
    selected: state.selected,
    timings: state.timings,
  };
}

// World positions and orientations of robot `name`'s links as the page draws them.
function linkPoses(name) {
  const r = state.robots.get(name);
  scene.updateMatrixWorld(true);
  return r.links.map((l) => {
    const p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
    l.matrixWorld.decompose(p, q, s);
    return { p: [p.x, p.y, p.z], q: [q.x, q.y, q.z, q.w] };
  });
}

function frameScene() {
  const box = new THREE.Box3();
  scene.traverse((o) => { if (o.isMesh && o.userData.kind === 'mesh') box.expandByObject(o); });
  if (box.isEmpty()) return;
  const c = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length();
  controls.target.copy(c);
  camera.position.set(c.x + size * 1.1, c.y + size * 0.55, c.z + size * 0.75);
  controls.update();
}

let readyResolve, readyReject;
const ready = new Promise((res, rej) => { readyResolve = res; readyReject = rej; });
window.kaboumView = {
  ready, summary, playStep, showSwept, selectStep, setPieces, setMeshes, setLabels, linkPoses,
  loadGltf, gltfSummary, gltfPosesAt, gltfPlay,
  // Resolves with gltfSummary() once the file chosen in the panel's input is loaded.
  gltfLoaded: () => gltf.loaded,
  joints: (name) => state.joints[name].slice(),
  // Resolves after two frames have been drawn (for screenshots).
  drawn: () => { invalidate(); return new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))); },
  get state() { return state; },
};

document.getElementById('show-pieces').addEventListener('change', (e) => setPieces(e.target.checked));
document.getElementById('show-meshes').addEventListener('change', (e) => setMeshes(e.target.checked));
document.getElementById('show-labels').addEventListener('change', (e) => setLabels(e.target.checked));
document.getElementById('show-swept').addEventListener('change', (e) => {
  if (!e.target.checked) showSwept(null);
  else if (state.selected !== null && state.planData.nodes[state.selected].motions) showSwept(state.selected);
});

// Draws only when something changed (the camera, a toggle, an animation): a software
// renderer (headless tests) then spends its time on nothing else.
let needsRender = true;
function invalidate() { needsRender = true; }
controls.addEventListener('change', invalidate);
window.addEventListener('resize', invalidate);
function loop() {
  if (gltf.playing) {
    gltf.mixer.update(gltf.clock.getDelta());
    if (!gltf.action.isRunning()) gltf.playing = false;
    invalidate();
  }
  if (needsRender) {
    needsRender = false;
    renderer.render(scene, camera);
    labelRenderer.render(scene, camera);
  }
  requestAnimationFrame(loop);
}

(async () => {
  try {
    const t0 = performance.now();
    const [sceneData, planData] = await Promise.all([fetchJson('/api/scene'), fetchJson('/api/plan')]);
    const t1 = performance.now();
    state.sceneData = sceneData;
    state.planData = planData;
    document.getElementById('title').textContent = 'KABouM view: ' + sceneData.name;
    buildScene(sceneData);
    renderPlan(planData);
    frameScene();
    statusLine.textContent = `${sceneData.robots.length} robots, ${sceneData.objects.length} objects, ` +
                             `${state.pieces.length} convex pieces`;
    const t2 = performance.now();
    loop();
    state.timings = { moduleStart, rendererMade, moduleLoaded: t0, fetched: t1 - t0, built: t2 - t1, firstFrame: performance.now() - t2 };
    readyResolve(summary());
  } catch (e) {
    statusLine.textContent = 'error: ' + e.message;
    readyReject(e);
  }
})();
