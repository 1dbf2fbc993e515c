// What the browser tests share: skipping without Chromium or WebSocket, checks with a
// running clock, child processes ended at exit, and headless Chromium driven through its
// DevTools protocol (one browser, one page; no npm package needed).
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import readline from 'node:readline';

export const SKIP = 77;
export function skip(why) { console.log('SKIPPED: ' + why); process.exit(SKIP); }

// "--name value" pairs of the command line.
export function parseArgs() {
  return Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => {
    if (a.startsWith('--')) acc.push([a.slice(2), all[i + 1]]);
    return acc;
  }, []));
}

// Skips without Chromium; runs the script again with node's WebSocket flag when needed.
export function needBrowser() {
  const chromium = process.env.CHROMIUM || ['/usr/bin/chromium', '/usr/bin/chromium-browser'].find((p) => fs.existsSync(p));
  if (!chromium) skip('no Chromium (install Debian\'s chromium: deploy/setup.sh), or set CHROMIUM');
  if (typeof WebSocket === 'undefined') {
    // node 20.10+ has WebSocket behind a flag: run again with it.
    const [major, minor] = process.versions.node.split('.').map(Number);
    if (major < 20 || (major === 20 && minor < 10) || process.execArgv.includes('--experimental-websocket')) {
      skip('node ' + process.versions.node + ' has no WebSocket (needs node >= 20.10)');
    }
    const again = spawnSync(process.execPath, ['--experimental-websocket', '--no-warnings', ...process.argv.slice(1)],
                            { stdio: 'inherit' });
    process.exit(again.status ?? 1);
  }
  return chromium;
}

const started = Date.now();
export const elapsed = () => ((Date.now() - started) / 1000).toFixed(1).padStart(5) + ' s ';
export const failures = [];
export function check(ok, what) {
  if (!ok) failures.push(what);
  console.log(elapsed() + (ok ? 'ok   ' : 'FAIL ') + what);
}

const children = [];
export function track(child) { children.push(child); return child; }
export function cleanup() { for (const c of children) { try { c.kill('SIGTERM'); } catch (e) { /* gone */ } } }
process.on('exit', cleanup);
export function deadline(seconds) {
  return setTimeout(() => { console.error(`FAIL: timed out after ${seconds} s`); cleanup(); process.exit(1); }, seconds * 1000);
}

// A line of a child's output matching `re`, within `ms`.
export function waitLine(stream, re, ms, what) {
  return new Promise((resolve, reject) => {
    const rl = readline.createInterface({ input: stream });
    const timer = setTimeout(() => reject(new Error('no ' + what + ' within ' + ms + ' ms')), ms);
    rl.on('line', (line) => {
      const m = line.match(re);
      if (m) { clearTimeout(timer); rl.close(); resolve(m); }
    });
  });
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Headless Chromium with one page: send (a DevTools command), evaluate (an expression in
// the page, awaiting a promise), screenshot (after `before` is evaluated), consoleLines.
export async function launchChromium(chromium, out) {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'kaboum-chromium-'));
  const browser = track(spawn(chromium, [
    '--headless=new', '--no-sandbox', '--disable-gpu-sandbox', '--no-first-run', '--no-default-browser-check',
    '--no-proxy-server', '--enable-unsafe-swiftshader', '--use-angle=swiftshader', '--window-size=1100,700',
    '--force-device-scale-factor=1',
    '--remote-debugging-port=0', '--user-data-dir=' + profile, 'about:blank'], { stdio: ['ignore', 'ignore', 'pipe'] }));
  process.on('exit', () => { try { fs.rmSync(profile, { recursive: true, force: true }); } catch (e) { /* busy */ } });
  const wsBrowser = (await waitLine(browser.stderr, /DevTools listening on (ws:\/\/\S+)/, 30000, 'DevTools URL'))[1];
  const devtools = new URL(wsBrowser);
  const targets = await (await fetch(`http://${devtools.host}/json/list`)).json();
  const pageTarget = targets.find((t) => t.type === 'page');
  console.log(elapsed() + 'Chromium ' + devtools.host);

  const ws = new WebSocket(pageTarget.webSocketDebuggerUrl);
  await new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = reject; });
  let nextId = 1;
  const pending = new Map();
  const consoleLines = [];
  ws.onmessage = (event) => {
    const msg = JSON.parse(event.data);
    if (msg.id && pending.has(msg.id)) {
      const { resolve, reject } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.error) reject(new Error(msg.error.message)); else resolve(msg.result);
    } else if (msg.method === 'Runtime.exceptionThrown') {
      consoleLines.push('exception: ' + JSON.stringify(msg.params.exceptionDetails.exception?.description ?? msg.params));
    } else if (msg.method === 'Runtime.consoleAPICalled') {
      consoleLines.push(msg.params.type + ': ' + msg.params.args.map((a) => a.value ?? a.description).join(' '));
    }
  };
  function send(method, params = {}) {
    const id = nextId++;
    ws.send(JSON.stringify({ id, method, params }));
    return new Promise((resolve, reject) => pending.set(id, { resolve, reject }));
  }
  async function evaluate(expression) {
    const r = await send('Runtime.evaluate', { expression, awaitPromise: true, returnByValue: true });
    if (r.exceptionDetails) throw new Error('page: ' + (r.exceptionDetails.exception?.description ?? r.exceptionDetails.text));
    return r.result.value;
  }
  async function screenshot(name, before) {
    if (before) await evaluate(before);
    const shot = await send('Page.captureScreenshot', { format: 'png' });
    const file = path.join(out, name);
    fs.writeFileSync(file, Buffer.from(shot.data, 'base64'));
    console.log(elapsed() + 'screenshot ' + file);
  }
  await send('Runtime.enable');
  await send('Page.enable');
  return { send, evaluate, screenshot, consoleLines, close: () => ws.close() };
}

// Prints the page's console, ends the children and exits 0 or 1 by the checks.
export function finish(page) {
  if (page && page.consoleLines.length) console.log('page console:\n  ' + page.consoleLines.join('\n  '));
  if (page) page.close();
  cleanup();
  if (failures.length) { console.log(failures.length + ' check(s) failed'); process.exit(1); }
  console.log('all checks passed');
  process.exit(0);
}
