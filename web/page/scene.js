// The 3D scene shared by the offline view (view.js) and the live page (live.js): a renderer
// with its camera, orbit controls and labels in a viewport element, the scene of a scene
// document (robots' links with their collision meshes and convex pieces, objects, statics,
// regions, locations: the JSON of /api/scene), the robots' joint values, and a step's motion
// (waypoints with each waypoint's link poses and held object pose) set at a path parameter.
// Draws only when something changed (invalidate), so a software renderer (headless tests)
// spends its time on nothing else.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { ConvexGeometry } from 'three/addons/geometries/ConvexGeometry.js';
import { CSS2DRenderer, CSS2DObject } from 'three/addons/renderers/CSS2DRenderer.js';

export { THREE, ConvexGeometry };

// --- helpers -------------------------------------------------------------------------------
export function setPose(object, pose) {
  object.position.set(pose.p[0], pose.p[1], pose.p[2]);
  object.quaternion.set(pose.q[0], pose.q[1], pose.q[2], pose.q[3]);
}
export function points(flat) {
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
export function pieceColour(i) { return palette[i % palette.length]; }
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

// --- the stage: renderer, camera, controls, draw loop ------------------------------------------
// A stage drawing into `viewport`. Its fields: scene, camera, controls, labelsGroup, the
// scene document's parts (robots: name -> {data, group, links}, objects: name -> group,
// pieces, meshes) and joints (robot name -> joint values); invalidate() asks for a frame,
// onFrame (optional) runs before each frame and may call invalidate.
export function createStage(viewport) {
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
  const labelsGroup = new THREE.Group();
  scene.add(labelsGroup);

  const stage = {
    scene, camera, controls, labelsGroup, rendererMade,
    robots: new Map(), objects: new Map(), pieces: [], meshes: [], joints: {},
    needsRender: true, onFrame: null,
    invalidate() { stage.needsRender = true; },
  };
  function resize() {
    const w = viewport.clientWidth, h = viewport.clientHeight;
    renderer.setSize(w, h);
    labelRenderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    stage.invalidate();
  }
  window.addEventListener('resize', resize);
  resize();
  controls.addEventListener('change', stage.invalidate);
  let looping = false;
  stage.loop = () => {
    if (looping) return;
    looping = true;
    const frame = () => {
      if (stage.onFrame) stage.onFrame();
      if (stage.needsRender) {
        stage.needsRender = false;
        renderer.render(scene, camera);
        labelRenderer.render(scene, camera);
      }
      requestAnimationFrame(frame);
    };
    frame();
  };
  // Resolves after two frames have been drawn (for screenshots).
  stage.drawn = () => {
    stage.invalidate();
    return new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  };
  return stage;
}

// --- the scene document ---------------------------------------------------------------------------
function bodyGroup(stage, name, kind, data, colour) {
  const group = new THREE.Group();
  group.name = name;
  group.userData.kind = kind;
  setPose(group, data.pose);
  const body = new THREE.Mesh(meshGeometry(data.mesh), new THREE.MeshLambertMaterial({ color: colour }));
  body.name = name + '/mesh';
  body.userData.kind = 'mesh';
  group.add(body);
  stage.meshes.push(body);
  const pieces = new THREE.Group();
  pieces.name = name + '/pieces';
  pieces.userData.kind = 'pieces';
  data.pieces.forEach((p, i) => {
    const m = pieceMesh(p.name, p.vertices, i);
    pieces.add(m);
    stage.pieces.push(m);
  });
  group.add(pieces);
  return group;
}

// Adds the parts of scene document `data` to the stage (robots at home).
export function buildScene(stage, data) {
  const { scene } = stage;
  for (const r of data.robots) {
    const robot = new THREE.Group();
    robot.name = r.name;
    robot.userData.kind = 'robot';
    const links = [];
    for (const l of r.links) {
      const link = bodyGroup(stage, r.name + '/' + l.name, 'link', l, 0x9aa4b0);
      link.userData.link = l.name;
      robot.add(link);
      links.push(link);
    }
    scene.add(robot);
    const tag = label(r.name);
    tag.position.set(r.base.p[0], r.base.p[1], r.base.p[2] - 0.05);
    stage.labelsGroup.add(tag);
    stage.robots.set(r.name, { data: r, group: robot, links });
    stage.joints[r.name] = r.home.slice();
  }
  for (const o of data.objects) {
    const g = bodyGroup(stage, o.name, 'object', o, 0x2e8b57);
    const tag = label(o.name);
    tag.position.set(0, 0, 0.14);
    g.add(tag);
    scene.add(g);
    stage.objects.set(o.name, g);
  }
  for (const s of data.statics) {
    const g = bodyGroup(stage, s.name, 'static', s, 0xc8a070);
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
  stage.invalidate();
}

// Points the camera at the scene's bodies.
export function frameScene(stage) {
  const { scene, camera, controls } = stage;
  const box = new THREE.Box3();
  scene.traverse((o) => { if (o.isMesh && o.userData.kind === 'mesh') box.expandByObject(o); });
  if (box.isEmpty()) return;
  const c = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length();
  controls.target.copy(c);
  camera.position.set(c.x + size * 1.1, c.y + size * 0.55, c.z + size * 0.75);
  controls.update();
}

// World positions and orientations of robot `name`'s links as the stage draws them.
export function linkPoses(stage, name) {
  const r = stage.robots.get(name);
  stage.scene.updateMatrixWorld(true);
  return r.links.map((l) => {
    const p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
    l.matrixWorld.decompose(p, q, s);
    return { p: [p.x, p.y, p.z], q: [q.x, q.y, q.z, q.w] };
  });
}

// --- motions ----------------------------------------------------------------------------------------
export function applyPoses(robot, poses) {
  poses.forEach((pose, i) => setPose(robot.links[i], pose));
}
const tmpA = new THREE.Quaternion(), tmpB = new THREE.Quaternion();
function blendPose(object, a, b, f) {
  object.position.set(a.p[0] + (b.p[0] - a.p[0]) * f, a.p[1] + (b.p[1] - a.p[1]) * f, a.p[2] + (b.p[2] - a.p[2]) * f);
  tmpA.set(a.q[0], a.q[1], a.q[2], a.q[3]);
  tmpB.set(b.q[0], b.q[1], b.q[2], b.q[3]);
  object.quaternion.slerpQuaternions(tmpA, tmpB, f);
}

// Sets motion m ({robot, waypoints, links, held}) at path parameter s (waypoint index +
// fraction): joints interpolated linearly, link poses blended between the waypoints' exact
// poses, the held object with them.
export function setMotionAt(stage, m, s) {
  const robot = stage.robots.get(m.robot);
  const last = m.waypoints.length - 1;
  const i = Math.min(Math.floor(s), Math.max(last - 1, 0));
  const f = last === 0 ? 0 : Math.min(Math.max(s - i, 0), 1);
  const j = Math.min(i + 1, last);
  const qa = m.waypoints[i], qb = m.waypoints[j];
  stage.joints[m.robot] = f === 1 ? qb.slice() : f === 0 ? qa.slice() : qa.map((v, k) => v + (qb[k] - v) * f);
  m.links[i].forEach((pose, k) => blendPose(robot.links[k], pose, m.links[j][k], f));
  stage.invalidate();
  const held = m.held && m.held[f < 1 ? i : j];
  if (held && held.object && stage.objects.has(held.object)) {
    const a = m.held[i] || held, b = m.held[j] || held;
    blendPose(stage.objects.get(held.object), a.pose, b.pose, f);
  }
  return { segment: i, fraction: f, q: stage.joints[m.robot].slice() };
}

// Animates `motions` one after the other through every waypoint (seconds per waypoint:
// options.secondsPerWaypoint, default 0.03); resolves with the samples shown. Each motion
// ends on its last waypoint exactly (joints and link poses as given, each held object at its
// last held pose).
export async function playMotions(stage, motions, options = {}) {
  const perWaypoint = options.secondsPerWaypoint ?? 0.03;
  const trace = [];
  for (let k = 0; k < motions.length; ++k) {
    const m = motions[k];
    const span = Math.max(m.waypoints.length - 1, 0);
    const duration = span * perWaypoint * 1000;
    const t0 = performance.now();
    await new Promise((resolve) => {
      const frame = () => {
        const t = performance.now() - t0;
        const s = duration > 0 ? Math.min(t / duration, 1) * span : span;
        trace.push({ motion: k, s, ...setMotionAt(stage, m, s) });
        if (s >= span) { resolve(); return; }
        requestAnimationFrame(frame);
      };
      frame();
    });
    stage.joints[m.robot] = m.waypoints[span].slice();
    applyPoses(stage.robots.get(m.robot), m.links[span]);
    // Each object the motion held ends exactly at its last held pose (where it was let go,
    // or where it still is), however few frames were drawn.
    const lastHeld = new Map();
    for (const h of m.held || []) if (h && h.object) lastHeld.set(h.object, h.pose);
    for (const [object, pose] of lastHeld) if (stage.objects.has(object)) setPose(stage.objects.get(object), pose);
    stage.invalidate();
  }
  return trace;
}

// Removes the scene document's parts from the stage (before another document is built).
export function clearScene(stage) {
  const kinds = new Set(['robot', 'object', 'static', 'region', 'location']);
  for (const o of [...stage.scene.children]) if (kinds.has(o.userData.kind)) stage.scene.remove(o);
  stage.labelsGroup.clear();
  stage.robots.clear();
  stage.objects.clear();
  stage.pieces.length = 0;
  stage.meshes.length = 0;
  for (const k of Object.keys(stage.joints)) delete stage.joints[k];
  stage.invalidate();
}
