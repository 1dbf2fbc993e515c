// The KABouM 3D view: the scene from /api/scene (robots' links with their collision meshes and
// convex pieces, objects, statics, regions, locations), the plan tree from /api/plan, a step's
// motion from /api/step (animated through its waypoints) and its bounding swept volume from
// /api/swept. A .glb opened in the panel (`kaboum scenario run DIR --gltf out.glb`) replaces the
// drawn scene with its own, one animation per plan branch to play. window.kaboumView is the
// page's hook for scripts and tests (see its fields).
import { THREE, ConvexGeometry, createStage, buildScene as buildStage, frameScene as frameStage, linkPoses as stageLinkPoses,
         playMotions, points, pieceColour } from './scene.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const moduleStart = performance.now();
const viewport = document.getElementById('viewport');
const statusLine = document.getElementById('status');

const stage = createStage(viewport);
const { scene, labelsGroup, rendererMade } = stage;
const invalidate = stage.invalidate;

// --- the scene ------------------------------------------------------------------------------
const state = {
  sceneData: null, planData: null, robots: stage.robots, objects: stage.objects, pieces: stage.pieces,
  meshes: stage.meshes, joints: stage.joints, selected: null, swept: null, sweptNode: null, animating: false,
  lastTrace: null,
};

function buildScene(data) {
  buildStage(stage, data);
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

// Animates step `node` through every waypoint of its motions (seconds per waypoint:
// options.secondsPerWaypoint, default 0.03); resolves with a trace of the samples shown.
async function playStep(node, options = {}) {
  const step = await stepData(node);
  state.animating = true;
  const trace = await playMotions(stage, step.motions, options);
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

function linkPoses(name) { return stageLinkPoses(stage, name); }
function frameScene() { frameStage(stage); }

let readyResolve, readyReject;
const ready = new Promise((res, rej) => { readyResolve = res; readyReject = rej; });
window.kaboumView = {
  ready, summary, playStep, showSwept, selectStep, setPieces, setMeshes, setLabels, linkPoses,
  loadGltf, gltfSummary, gltfPosesAt, gltfPlay,
  // Resolves with gltfSummary() once the file chosen in the panel's input is loaded.
  gltfLoaded: () => gltf.loaded,
  joints: (name) => state.joints[name].slice(),
  // Resolves after two frames have been drawn (for screenshots).
  drawn: stage.drawn,
  get state() { return state; },
};

document.getElementById('show-pieces').addEventListener('change', (e) => setPieces(e.target.checked));
document.getElementById('show-meshes').addEventListener('change', (e) => setMeshes(e.target.checked));
document.getElementById('show-labels').addEventListener('change', (e) => setLabels(e.target.checked));
document.getElementById('show-swept').addEventListener('change', (e) => {
  if (!e.target.checked) showSwept(null);
  else if (state.selected !== null && state.planData.nodes[state.selected].motions) showSwept(state.selected);
});

// The glTF export's animation advances with the draw loop.
stage.onFrame = () => {
  if (gltf.playing) {
    gltf.mixer.update(gltf.clock.getDelta());
    if (!gltf.action.isRunning()) gltf.playing = false;
    invalidate();
  }
};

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
    stage.loop();
    state.timings = { moduleStart, rendererMade, moduleLoaded: t0, fetched: t1 - t0, built: t2 - t1, firstFrame: performance.now() - t2 };
    readyResolve(summary());
  } catch (e) {
    statusLine.textContent = 'error: ' + e.message;
    readyReject(e);
  }
})();
