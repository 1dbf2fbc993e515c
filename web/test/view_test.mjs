// Browser test of the 3D view: starts `kaboum view SCENARIO --port 0`, drives headless Chromium
// through its DevTools protocol (one browser, one page; no npm package needed) and checks the
// page's scene graph through window.kaboumView against independent sources (the URDF's links,
// scene.json's objects, regions and statics), then the step animation of a pick step against
// the step's waypoints (the page's final joints equal the plan's to 1e-6, its link poses equal
// the server's forward kinematics there), then the glTF export (`kaboum scenario run --gltf`):
// one animation per plan branch, read by `assimp info` and opened in the page through its file
// input, whose animated link and object nodes sit where the server's forward kinematics and
// held poses put them at the step's waypoint times. Writes screenshots to --out.
// Usage: node view_test.mjs --kaboum BIN --scenario DIR --out DIR
// Exit 0 pass, 1 fail, 77 skipped (no Chromium, no WebSocket in this node, no three.js).
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { check, deadline, elapsed, finish, launchChromium, needBrowser, parseArgs, skip, track, waitLine } from './browser.mjs';

const args = parseArgs();
const kaboum = args.kaboum, scenario = args.scenario, out = args.out || 'view_artefacts';
const webDir = args.web || path.join(path.dirname(new URL(import.meta.url).pathname), '..');
const chromium = needBrowser();
if (!fs.existsSync(path.join(webDir, 'node_modules', 'three', 'build', 'three.module.min.js'))) {
  skip('three.js is not installed in ' + webDir + '/node_modules (run deploy/setup.sh: npm ci in web/)');
}
if (!kaboum || !scenario) { console.error('usage: --kaboum BIN --scenario DIR --out DIR'); process.exit(1); }
fs.mkdirSync(out, { recursive: true });
const timer = deadline(150);

// --- the server and the browser ---------------------------------------------------------------
const view = track(spawn(kaboum, ['view', scenario, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] }));
const url = (await waitLine(view.stdout, /serving (http:\/\/\S+)/, 60000, 'kaboum view URL'))[1];
console.log(elapsed() + 'kaboum view at ' + url);
const page = await launchChromium(chromium, out);
const { send, evaluate, consoleLines } = page;
const screenshot = (name) => page.screenshot(name, 'window.kaboumView.drawn()');

await send('Page.navigate', { url });
let summary = null;
for (let i = 0; i < 600 && summary === null; ++i) {
  summary = await evaluate('window.kaboumView ? window.kaboumView.ready : null').catch((e) => {
    console.error(e.message); return null;
  });
  if (summary === null) await new Promise((r) => setTimeout(r, 100));
}
console.log(elapsed() + 'page ready ' + JSON.stringify(summary && summary.timings));
if (summary === null) { console.error(consoleLines.join('\n')); throw new Error('the page never became ready'); }

// --- the scene graph against independent sources ------------------------------------------------
const sceneFile = path.join(scenario, 'scene.json');
const sceneJson = JSON.parse(fs.readFileSync(sceneFile, 'utf8'));
const apiScene = await (await fetch(url + 'api/scene')).json();
for (const spec of sceneJson.robots) {
  const urdf = fs.readFileSync(path.resolve(scenario, spec.urdf), 'utf8');
  const urdfLinks = [], urdfCollides = new Set();
  for (const m of urdf.matchAll(/<link\s+name="([^"]+)"\s*(?:\/>|>([\s\S]*?)<\/link>)/g)) {
    urdfLinks.push(m[1]);
    if ((m[2] || '').includes('<collision')) urdfCollides.add(m[1]);
  }
  const robot = summary.robots.find((r) => r.name === spec.name);
  check(!!robot, `robot ${spec.name} is in the page`);
  if (!robot) continue;
  check(JSON.stringify([...robot.links].sort()) === JSON.stringify([...urdfLinks].sort()),
        `${spec.name}: the page's links are the URDF's ${urdfLinks.length} (${robot.links.join(' ')})`);
  const served = apiScene.robots.find((r) => r.name === spec.name);
  for (const link of served.links) {
    const names = link.pieces.map((p) => p.name);
    check(names.length > 0 === urdfCollides.has(link.name) && names.every((n) => robot.pieces.includes(n)),
          `${spec.name}/${link.name}: every convex piece by name (${names.length}` +
          (urdfCollides.has(link.name) ? ')' : ', no collision geometry in the URDF)'));
  }
  check(robot.pieces.length === served.links.reduce((n, l) => n + l.pieces.length, 0),
        `${spec.name}: no convex piece beyond the served ones (${robot.pieces.length})`);
}
const objectNames = sceneJson.objects.map((o) => o.name);
check(objectNames.length === 4 && objectNames.every((n) => summary.objects.some((o) => o.name === n && o.pieces.length > 0)),
      `the objects ${objectNames.join(' ')} with their pieces`);
check(sceneJson.regions.every((r) => summary.regions.includes(r.name)) && summary.regions.includes('dishwasher'),
      'the dishwasher region');
check(sceneJson.static.every((s) => summary.statics.some((t) => t.name === s.name)) &&
      summary.statics.some((t) => t.name === 'bar'), 'the bar');
check(sceneJson.locations.every((l) => summary.locations.includes(l.name)), `all ${sceneJson.locations.length} locations`);
await screenshot('scene.png');
await evaluate('window.kaboumView.setPieces(true), window.kaboumView.setMeshes(false)');
check((await evaluate('window.kaboumView.summary()')).piecesVisible, 'the pieces toggle shows every piece');
await screenshot('pieces.png');
await evaluate('window.kaboumView.setPieces(false), window.kaboumView.setMeshes(true)');

const plan = await (await fetch(url + 'api/plan')).json();
check(plan.available && summary.plan && summary.plan.actions === plan.actions, `the plan tree (${plan.actions} actions)`);
const pick = plan.nodes.find((n) => n.kind === 'action' && n.text.startsWith('pickUp') && n.motions > 0);
check(!!pick, 'a pick step in the plan: ' + (pick ? pick.text : 'none'));
const swept = await evaluate(`window.kaboumView.showSwept(${pick.id})`);
check(swept > 0 && (await evaluate('window.kaboumView.summary()')).swept.pieces === swept,
      `the swept volume of ${pick.text}: ${swept} pieces`);
await screenshot('swept.png');
await evaluate('window.kaboumView.showSwept(null)');

// --- the step animation --------------------------------------------------------------------------
const step = await (await fetch(url + 'api/step?node=' + pick.id)).json();
const result = await evaluate(`window.kaboumView.playStep(${pick.id}, {secondsPerWaypoint: 0.02})`);
const motion = step.motions[step.motions.length - 1];
const finalQ = motion.waypoints[motion.waypoints.length - 1];
const pageQ = await evaluate(`window.kaboumView.joints(${JSON.stringify(motion.robot)})`);
const qError = Math.max(...finalQ.map((v, i) => Math.abs(v - pageQ[i])));
check(qError <= 1e-6, `after ${pick.text} the page's joints equal the plan's (max error ${qError.toExponential(2)})`);
check(JSON.stringify(plan.nodes[pick.id].final[motion.robot]) === JSON.stringify(finalQ),
      'the plan tree\'s final joints of the step are its last waypoint');
// The trace went forward through the waypoints, every sample on the joint-space path.
let forward = true, onPath = 0;
for (let k = 0; k < result.trace.length; ++k) {
  const t = result.trace[k], prev = result.trace[k - 1];
  if (prev && prev.motion === t.motion && t.s < prev.s) forward = false;
  const m = step.motions[t.motion];
  const a = m.waypoints[t.segment], b = m.waypoints[Math.min(t.segment + 1, m.waypoints.length - 1)];
  const err = Math.max(...a.map((v, i) => Math.abs(v + (b[i] - v) * t.fraction - t.q[i])));
  onPath = Math.max(onPath, err);
}
const lastSample = result.trace[result.trace.length - 1];
check(forward && lastSample.s === motion.waypoints.length - 1,
      `the animation ran forward through all ${motion.waypoints.length} waypoints (${result.samples} frames)`);
check(onPath <= 1e-9, `every frame's joints lie on the waypoints' joint-space path (${onPath.toExponential(2)})`);
const fk = await (await fetch(url + `api/pose?robot=${motion.robot}&q=${finalQ.join(',')}`)).json();
const drawn = await evaluate(`window.kaboumView.linkPoses(${JSON.stringify(motion.robot)})`);
let poseError = 0;
fk.links.forEach((pose, i) => pose.p.forEach((v, k) => { poseError = Math.max(poseError, Math.abs(v - drawn[i].p[k])); }));
check(poseError <= 1e-5, `the drawn links sit at the forward kinematics of the final joints (${poseError.toExponential(2)} m)`);
await screenshot('step.png');

// --- the glTF export -----------------------------------------------------------------------------
const glbFile = path.resolve(out, 'bartender.glb');
const exported = spawnSync(kaboum, ['scenario', 'run', scenario, '--gltf', glbFile], { encoding: 'utf8' });
check(exported.status === 0 && fs.existsSync(glbFile),
      `kaboum scenario run --gltf wrote ${path.basename(glbFile)} (exit ${exported.status}${exported.stderr ? ': ' + exported.stderr.trim() : ''})`);
// The file's JSON chunk, read here (not by the page): the animations and their step times.
const glb = fs.readFileSync(glbFile);
check(glb.readUInt32LE(0) === 0x46546C67 && glb.readUInt32LE(8) === glb.length, 'a glTF binary of the right length');
const gltfJson = JSON.parse(glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8'));
const animations = gltfJson.animations || [];
check(animations.length === plan.branches,
      `one animation per plan branch (${animations.length} animations, ${plan.branches} branches)`);
const assimp = ['/usr/bin/assimp', '/usr/local/bin/assimp'].find((p) => fs.existsSync(p));
if (!assimp) {
  console.log(elapsed() + 'skip assimp info: assimp is not installed (deploy/setup.sh installs assimp-utils)');
} else {
  const info = spawnSync(assimp, ['info', glbFile], { encoding: 'utf8' });
  const count = Number((info.stdout.match(/^Animations:\s+(\d+)/m) || [])[1]);
  const named = info.stdout.split('Named Animations:')[1] || '';
  check(info.status === 0 && count === plan.branches && animations.every((a) => named.includes(`'${a.name}'`)),
        `assimp info reads it: ${count} animations, each by name`);
}
const input = await send('Runtime.evaluate', { expression: 'document.getElementById("open-gltf")' });
await send('DOM.enable');
await send('DOM.setFileInputFiles', { files: [glbFile], objectId: input.result.objectId });
const gltfSummary = await evaluate('window.kaboumView.gltfLoaded()');
check(gltfSummary.animations.length === plan.branches &&
      gltfSummary.animations.every((a, i) => {
        const steps = animations[i].extras.steps;
        return a.name === animations[i].name && Math.abs(a.duration - (steps.length ? steps[steps.length - 1].end : 0)) < 1e-3;
      }), `the page opens it: ${gltfSummary.animations.length} animations, each as long as its branch's steps ` +
      `(${gltfSummary.animations.map((a) => a.duration.toFixed(1)).join(' ')} s)`);
const linkNames = summary.robots.flatMap((r) => r.links.map((l) => r.name + '/' + l));
check(linkNames.every((n) => gltfSummary.nodes.includes(n)) && objectNames.every((n) => gltfSummary.nodes.includes(n)),
      `its nodes hold every link (${linkNames.length}) and object`);
// The pick step in the first branch that runs it: at each waypoint's time, every link node at
// the forward kinematics of the waypoint and the held object at its held pose (float32: 1e-4).
const branchIndex = animations.findIndex((a) => a.extras.steps.some((s) => s.node === pick.id));
const pickTimes = animations[branchIndex].extras.steps.find((s) => s.node === pick.id);
const moving = step.motions.filter((m) => m.waypoints.length > 0);
let gltfError = 0, heldError = 0, heldChecked = 0, samples = 0;
for (let k = 0; k < moving.length; ++k) {
  const m = moving[k], times = pickTimes.motions[k].times;
  const picks = [0, Math.floor(m.waypoints.length / 2), m.waypoints.length - 1];
  m.held.forEach((h, i) => { if (h && !picks.includes(i)) picks.push(i); });
  for (const i of picks.slice(0, 8)) {
    const poses = await evaluate(`window.kaboumView.gltfPosesAt(${branchIndex}, ${times[i]})`);
    const fkAt = await (await fetch(url + `api/pose?robot=${m.robot}&q=${m.waypoints[i].join(',')}`)).json();
    const links = apiScene.robots.find((r) => r.name === m.robot).links;
    fkAt.links.forEach((pose, l) => pose.p.forEach((v, c) => {
      gltfError = Math.max(gltfError, Math.abs(v - poses[m.robot + '/' + links[l].name].p[c]));
    }));
    if (m.held[i]) {
      ++heldChecked;
      m.held[i].pose.p.forEach((v, c) => { heldError = Math.max(heldError, Math.abs(v - poses[m.held[i].object].p[c])); });
    }
    ++samples;
  }
}
check(samples > 0 && gltfError <= 1e-4,
      `animation ${branchIndex}: at ${samples} waypoint times of ${pick.text} every link node sits at the forward kinematics (${gltfError.toExponential(2)} m)`);
check(heldChecked > 0 && heldError <= 1e-4,
      `the held object follows the tool (${heldChecked} waypoints, ${heldError.toExponential(2)} m)`);
await evaluate(`window.kaboumView.gltfPosesAt(${branchIndex}, ${pickTimes.motions[0].times[Math.floor(moving[0].waypoints.length / 2)]})`);
await screenshot('gltf.png');

clearTimeout(timer);
finish(page);
