// Browser test of the live view: starts kaboumd with --http on a private DDS domain and a
// simulated kaboum-exec at time scale 0 (every step starts and ends at once), opens the live
// page (/live.html) in headless Chromium, submits the real-geometry BARTENDER with
// `kaboum submit --watch --json`, and checks that the page received exactly each executed
// step's running and succeeded events, the steps in the order the CLI saw them finish (its
// own DDS watch: an independent reader), and shows the daemon's verified outcome; then
// restarts kaboumd on the same port and checks that the page reconnects and shows the
// request again from a fresh snapshot: its verdict, message and plan republished from the
// daemon's journal, and its executed steps. The page's 3D view: the request's scene with every
// robot's links named as in the robot's URDF (read here), each executed step's trajectory
// played in execution order, and at the end each robot's joint values equal to the final
// position of its last executed trajectory in the CLI's watch --json (to 1e-6). Writes
// screenshots to --out (live_3d.png: the 3D view at the end). Last, a request that finds no
// plan (a wall in FORCE SENSING): the page lists its structured failures (stage, link, body)
// and highlights the link and the body in the 3D view (live_failure.png).
// Usage: node live_test.mjs --kaboum BIN --kaboumd BIN --exec BIN --root SOURCE_DIR --out DIR
// Exit 0 pass, 1 fail, 77 skipped (no Chromium, no WebSocket in this node).
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { check, deadline, elapsed, finish, launchChromium, needBrowser, parseArgs, sleep, track, waitLine } from './browser.mjs';

const args = parseArgs();
const root = args.root, out = args.out || 'view_artefacts';
const chromium = needBrowser();
if (!args.kaboum || !args.kaboumd || !args.exec || !root) {
  console.error('usage: --kaboum BIN --kaboumd BIN --exec BIN --root SOURCE_DIR --out DIR');
  process.exit(1);
}
fs.mkdirSync(out, { recursive: true });
const timer = deadline(120);

// A private loopback DDS domain and discovery tag, a free TCP port, a state folder.
const env = { ...process.env, KABOUM_DDS_DOMAIN: String(150 + (process.pid % 70)),
              KABOUM_DDS_TAG: 'kaboum-live-test-' + process.pid, KABOUM_DDS_XML: '' };
const port = await new Promise((resolve) => {
  const s = net.createServer().listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); });
});
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'kaboum-live-'));
process.on('exit', () => { try { fs.rmSync(work, { recursive: true, force: true }); } catch (e) { /* busy */ } });
const daemonArgs = ['--state-dir', path.join(work, 'state'), '--scene-root', path.join(root, 'scenarios'),
                    '--http', '127.0.0.1:' + port];
async function startDaemon() {
  const d = track(spawn(args.kaboumd, daemonArgs, { env, stdio: ['ignore', 'pipe', 'inherit'] }));
  await waitLine(d.stdout, /live view at (http:\/\/\S+)/, 30000, 'kaboumd live view URL');
  return d;
}
let daemon = await startDaemon();
console.log(elapsed() + 'kaboumd --http 127.0.0.1:' + port);
track(spawn(args.exec, ['--time-scale', '0', '--hidden-world',
                                            path.join(root, 'data/demo/bartender_tamp.hidden.json')],
            { env, stdio: ['ignore', 'ignore', 'inherit'] }));

const page = await launchChromium(chromium, out);
const { send, evaluate } = page;
const summary = () => evaluate('window.kaboumLive.summary()');
async function until(what, ok, ms) {
  const end = Date.now() + ms;
  let s = null;
  while (Date.now() < end) {
    s = await summary().catch(() => null);
    if (s && ok(s)) return s;
    await sleep(100);
  }
  check(false, what + ' (timed out: ' + JSON.stringify(s).slice(0, 400) + ')');
  return s;
}
await send('Page.navigate', { url: `http://127.0.0.1:${port}/live.html` });
await until('the page connects', (s) => s.connected && s.snapshots === 1, 20000);
check(true, 'the page connected to the live feed');

// --- one executed request --------------------------------------------------------------------
const bartender = path.join(root, 'scenarios', 'bartender');
const submit = spawnSync(args.kaboum, ['submit', path.join(bartender, 'domain.kab'), path.join(bartender, 'problem.kab'),
                                                     path.join(bartender, 'scene.json'), '--tamp-dir', 'bartender', '--watch', '--json'],
                         { env, encoding: 'utf8', timeout: 90000 });
let watched = null;
try { watched = JSON.parse(submit.stdout); } catch (e) { /* checked below */ }
check(submit.status === 0 && watched && watched.state === 'succeeded',
      `kaboum submit --watch: ${watched ? watched.state + ' (' + watched.message + ')' : 'no JSON: ' + submit.stderr}`);
const id = watched.client_id + '/' + watched.request_id;
// The CLI's executed steps in order (without progress updates and the end marker).
const cliSteps = watched.steps.filter((s) => s.node !== '__end__').map((s) => s.node + ' ' + s.state);
const final = await until('the page shows the request\'s verdict and its end step',
                          (s) => s.requests.some((r) => r.client_id + '/' + r.request_id === id && r.status &&
                                                 r.status.state === 'succeeded' && r.steps.some((x) => x.node_id === '__end__')), 20000);
const received = final.requests.find((r) => r.client_id + '/' + r.request_id === id);
const pageSteps = received.steps.filter((s) => s.node_id !== '__end__' && !(s.state === 'running' && s.progress > 0))
                                .map((s) => s.node_id + ' ' + s.state);
const nodes = [...new Set(cliSteps.map((s) => s.split(' ')[0]))];
// The executor runs at time scale 0: every motion takes no time, so a step's running and
// succeeded states are written back to back. The page must still receive both for every
// step, and all of a step's events before the next step's: execution order is the order
// the steps finished on the CLI's own watch (an independent DDS reader).
const expected = nodes.flatMap((n) => [n + ' running', n + ' succeeded']);
check(nodes.length > 0 && JSON.stringify(pageSteps) === JSON.stringify(expected),
      `the page received each of the ${nodes.length} executed steps' running and succeeded events, in execution order ` +
      `(${pageSteps.join(', ')})`);
const finished = (list) => list.filter((s) => s.endsWith(' succeeded')).map((s) => s.split(' ')[0]);
check(JSON.stringify(finished(pageSteps)) === JSON.stringify(finished(cliSteps)),
      `the page's steps finished in the order the CLI saw (${finished(pageSteps).join(' ')})`);
await evaluate(`window.kaboumLive.select(${JSON.stringify(id)})`);
const shown = await summary();
check(shown.outcome === 'succeeded: goal verified', `the page shows the verified outcome ("${shown.outcome}")`);
await page.screenshot('live.png');

// --- the 3D view -----------------------------------------------------------------------------
const sceneFile = JSON.parse(fs.readFileSync(path.join(bartender, 'scene.json'), 'utf8'));
const urdfLinks = (file) => [...fs.readFileSync(path.resolve(bartender, file), 'utf8')
  .matchAll(/<link\s+name="([^"]+)"/g)].map((m) => m[1]);
let view3d = null;
for (const end = Date.now() + 30000; Date.now() < end;) {
  view3d = await evaluate('window.kaboumLive.scene3d()');
  if (view3d.ready || view3d.error) break;
  await sleep(200);
}
check(view3d.ready && view3d.request === id, `the page shows the request's 3D scene (${JSON.stringify(view3d).slice(0, 300)})`);
for (const r of sceneFile.robots) {
  const shown = view3d.robots.find((x) => x.name === r.name);
  const expectedLinks = urdfLinks(r.urdf);
  check(shown && expectedLinks.length > 0 && expectedLinks.every((l) => shown.links.includes(l)),
        `the 3D scene has robot ${r.name} with its URDF's links by name (${shown ? shown.links.join(' ') : 'missing'})`);
}
view3d = await evaluate('window.kaboumLive.idle3d()');
const moving = nodes.filter((n) => watched.trajectories.some((t) => t.node === n));
check(view3d.error === null && JSON.stringify(view3d.played) === JSON.stringify(nodes),
      `the page played each executed step's trajectory in execution order (${view3d.played.length} steps, ` +
      `${moving.length} moving${view3d.error ? ', error: ' + view3d.error : ''})`);
// The final joint values: per robot, the last position of its last executed trajectory.
const finalQ = new Map();
for (const n of nodes) for (const t of watched.trajectories.filter((x) => x.node === n)) finalQ.set(t.robot, t.positions[t.positions.length - 1]);
check(finalQ.size > 0, `the CLI's watch --json has the executed steps' trajectories (${finalQ.size} robots move)`);
for (const [robot, q] of finalQ) {
  const shown = view3d.robots.find((x) => x.name === robot);
  const err = shown && shown.joints.length === q.length ? Math.max(...q.map((v, i) => Math.abs(v - shown.joints[i]))) : Infinity;
  check(err <= 1e-6, `at the end the page's joint values of ${robot} are the last step's final joint values (max error ${err})`);
}
// The held objects moved with the grippers: each object's pose on the page is where the last
// step that held it let it go (its pose at the step's last held waypoint, /api/step: the
// tool's pose there times the grasp), to 1e-6.
const released = new Map();  // object -> pose at its release
for (const n of nodes) {
  const reply = await fetch(`http://127.0.0.1:${port}/api/step?client_id=${encodeURIComponent(watched.client_id)}` +
                            `&request_id=${encodeURIComponent(watched.request_id)}&node=${encodeURIComponent(n)}`);
  if (!reply.ok) continue;
  for (const m of (await reply.json()).motions) {
    for (const h of m.held || []) if (h && h.object) released.set(h.object, h.pose);
  }
}
check(released.size > 0, `the plan's steps carry the held objects' poses (${[...released.keys()].join(' ')})`);
for (const [object, pose] of released) {
  const shownPose = await evaluate(`window.kaboumLive.objectPose(${JSON.stringify(object)})`);
  const err = shownPose ? Math.max(...pose.p.map((v, i) => Math.abs(v - shownPose.p[i])),
                                   ...pose.q.map((v, i) => Math.abs(Math.abs(v) - Math.abs(shownPose.q[i])))) : Infinity;
  check(err <= 1e-6, `${object} ends where its gripper placed it (max error ${err})`);
}
await page.screenshot('live_3d.png', 'window.kaboumLive.drawn()');

// --- kaboumd restarts ------------------------------------------------------------------------
daemon.kill('SIGTERM');
await new Promise((r) => daemon.once('exit', r));
await until('the page notices the daemon is gone', (s) => !s.connected, 10000);
check(true, 'the page noticed that kaboumd stopped');
daemon = await startDaemon();
const again = await until('the page reconnects with a fresh snapshot', (s) => s.connected && s.connections >= 2 && s.snapshots >= 2, 20000);
check(again.connected && again.snapshots >= 2, `after the restart the page reconnected (${again.connections} connections, ${again.snapshots} snapshots)`);
// The restarted daemon republishes the finished request from its journal (verdict, reason,
// message, plan), and the executor's durable step statuses bring its steps back.
const back = await until('the restarted daemon\'s snapshot holds the request\'s verdict, plan and executed steps',
                         (s) => s.requests.some((r) => r.client_id + '/' + r.request_id === id && r.plan &&
                                                r.status && r.status.state === 'succeeded' &&
                                                r.steps.some((x) => x.node_id === '__end__')), 20000);
const restored = back && back.requests.find((r) => r.client_id + '/' + r.request_id === id);
check(!!restored, 'the request, its plan and its verdict are on the page again');
const doneAgain = new Set(restored ? restored.steps.filter((x) => x.state === 'succeeded').map((x) => x.node_id) : []);
check(nodes.every((n) => doneAgain.has(n)),
      `after the restart the page shows each of the ${nodes.length} executed steps succeeded (${[...doneAgain].join(' ')})`);
await evaluate(`window.kaboumLive.select(${JSON.stringify(id)})`);
const shownAgain = await summary();
check(shownAgain.outcome === 'succeeded: goal verified',
      `after the restart the page shows the final verified outcome ("${shownAgain.outcome}")`);
await page.screenshot('live_reconnected.png');

// --- a failure shown where it happened --------------------------------------------------------
// FORCE SENSING with a wall between the containers and the bins (as the FailureReasons
// integration tests build it): no plan, and the status's structured failures name the
// transfer stage, the arm's link that hits and the wall; the page lists them and
// highlights that link and the wall in the 3D view.
const forceDir = path.join(root, 'scenarios', 'force_sensing');
const walled = JSON.parse(fs.readFileSync(path.join(forceDir, 'scene.json'), 'utf8'));
for (const r of walled.robots) delete r.prefer;
walled.static.push({ name: 'wall', shape: { box: [0.5, 0.03, 0.5] }, pose: { xyz: [0.55, -0.2, 0.25] } });
const walledPath = path.join(work, 'walled_scene.json');
fs.writeFileSync(walledPath, JSON.stringify(walled));
const failing = spawnSync(args.kaboum, ['submit', path.join(forceDir, 'domain.kab'), path.join(forceDir, 'problem.kab'),
                                         walledPath, '--tamp-dir', 'force_sensing', '--watch', '--json'],
                          { env, encoding: 'utf8', timeout: 90000 });
let failed = null;
try { failed = JSON.parse(failing.stdout); } catch (e) { /* checked below */ }
check(failed && failed.state === 'failed', `the walled FORCE SENSING fails (${failed ? failed.state + ': ' + failed.message : failing.stderr})`);
const failedId = failed.client_id + '/' + failed.request_id;
await until('the page has the failed request\'s structured failures',
            (s) => s.requests.some((r) => r.client_id + '/' + r.request_id === failedId && r.status && r.status.state === 'failed'), 20000);
await evaluate(`window.kaboumLive.select(${JSON.stringify(failedId)})`);
let shownFailure = null;
for (const end = Date.now() + 30000; Date.now() < end;) {
  shownFailure = await evaluate('({ summary: window.kaboumLive.summary(), view: window.kaboumLive.scene3d(), ' +
                                `status: window.kaboumLive.state.requests.get(${JSON.stringify(failedId)}).status })`);
  if (shownFailure.view.ready && shownFailure.view.request === failedId && shownFailure.view.highlighted.length > 0) break;
  await sleep(200);
}
const transfer = (shownFailure.status.failures || []).filter((f) => f.stage === 'transfer' && f.body === 'static wall' && f.link);
check(transfer.length > 0, `the failed request's status names transfer collisions of an arm link with the wall ` +
      `(${JSON.stringify((shownFailure.status.failures || []).slice(0, 2))})`);
const lines = shownFailure.summary.failure;
check(lines.some((l) => l.startsWith('transfer collision') && l.includes('hit static wall') && l.includes('arm link ' + transfer[0].link)),
      `the page lists the failure where it happened (${lines.slice(0, 3).join(' | ')})`);
check(lines.some((l) => l.startsWith('failed: no_plan')), `the page shows the request's reason (${lines.slice(-1)})`);
const highlighted = shownFailure.view.highlighted;
check(highlighted.includes('wall') && highlighted.includes('arm/' + transfer[0].link),
      `the 3D view highlights the wall and the arm's link ${transfer[0].link} (${highlighted.join(', ')})`);
await page.screenshot('live_failure.png', 'window.kaboumLive.drawn()');

clearTimeout(timer);
finish(page);
