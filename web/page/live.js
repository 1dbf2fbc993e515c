// The live page of `kaboumd --http` (view/live_feed.h): the daemon's requests and, for the
// selected one, its plan tree with each step's state and the executor's events, as they
// come (server-sent events from /events). Every connection starts with a snapshot of the
// current state, so after the daemon restarts the page shows it again. window.kaboumLive
// is the page's hook for scripts and tests. The selected request's scene shows in 3D
// (scene.js, from /api/scene) and its robots move along each step's joint trajectory
// (/api/step: the trajectory's waypoints with their link poses) as the step starts; the
// page works without three.js, only the 3D view is missing then. Failures show where they
// happened: the failed steps and the request's reasons as text, and the robot links and
// bodies its structured failures name highlighted in the 3D view.
const state = { connected: false, connections: 0, snapshots: 0, requests: new Map(), selected: null, received: [] };
const key = (m) => m.client_id + '/' + m.request_id;
function request(m) {
  const k = key(m);
  if (!state.requests.has(k)) {
    state.requests.set(k, { client_id: m.client_id, request_id: m.request_id, status: null, plan: null, steps: [] });
  }
  return state.requests.get(k);
}

let source = null;
function connect() {
  source = new EventSource('/events');
  source.onopen = () => { state.connected = true; state.connections++; render(); };
  source.onerror = () => {
    state.connected = false;
    render();
    // The browser retries a dropped connection itself; one it gave up on (an HTTP error)
    // is opened again here.
    if (source.readyState === EventSource.CLOSED) setTimeout(connect, 1000);
  };
  source.addEventListener('snapshot', (e) => {
    const snapshot = JSON.parse(e.data);
    state.snapshots++;
    state.requests = new Map(snapshot.requests.map((r) => [key(r), r]));
    if (state.selected === null && snapshot.requests.length) state.selected = key(snapshot.requests[snapshot.requests.length - 1]);
    render();
  });
  for (const type of ['status', 'plan', 'step']) {
    source.addEventListener(type, (e) => {
      const m = JSON.parse(e.data);
      const r = request(m);
      if (type === 'status') r.status = m.status;
      if (type === 'plan') r.plan = m.plan;
      if (type === 'step') {
        r.steps.push(m.step);
        if (key(m) === view3d.request && view3d.ready) follow(key(m), m.step);
      }
      state.received.push({ id: Number(e.lastEventId), type, request: key(m), ...(m.step || {}), status: m.status?.state });
      if (state.selected === null) state.selected = key(m);
      render();
    });
  }
}

// The latest state of each node among a request's steps.
function stepStates(r) {
  const out = new Map();
  for (const s of r.steps) out.set(s.node_id, s.state);
  return out;
}

function renderPlan(node, states) {
  const ul = document.createElement('ul');
  let n = node;
  while (n) {
    const li = document.createElement('li');
    const span = document.createElement('span');
    span.dataset.node = n.id;
    span.textContent = n.kind === 'goal' ? '(goal)' : `${n.action}(${(n.args || []).join(', ')})`;
    const s = states.get(n.id);
    if (s) span.className = s;
    li.appendChild(span);
    ul.appendChild(li);
    if (n.kind === 'sense') {
      for (const [outcome, child] of Object.entries(n.branches || {})) {
        const bi = document.createElement('li');
        const o = document.createElement('span');
        o.className = 'outcome';
        o.textContent = `? ${n.sensed} = ${outcome}`;
        bi.appendChild(o);
        bi.appendChild(renderPlan(child, states));
        ul.appendChild(bi);
      }
      break;
    }
    n = n.next;
  }
  return ul;
}

function render() {
  const connection = document.getElementById('connection');
  connection.textContent = state.connected ? 'connected' : 'disconnected: reconnecting…';
  connection.className = state.connected ? 'up' : 'down';
  const body = document.querySelector('#requests tbody');
  body.replaceChildren(...[...state.requests.values()].map((r) => {
    const tr = document.createElement('tr');
    const k = key(r);
    if (k === state.selected) tr.className = 'selected';
    const st = r.status || {};
    for (const text of [k, st.state || '?', st.phase || '', [st.reason, st.message].filter(Boolean).join(': '),
                        String(new Set(r.steps.filter((s) => s.node_id !== '__end__').map((s) => s.node_id)).size)]) {
      const td = document.createElement('td');
      td.textContent = text;
      tr.appendChild(td);
    }
    tr.addEventListener('click', () => { state.selected = k; render(); });
    return tr;
  }));
  const r = state.requests.get(state.selected);
  const plan = document.getElementById('plan'), events = document.getElementById('events');
  const outcome = document.getElementById('outcome');
  if (!r) return;
  show3d(state.selected);
  document.getElementById('detail-title').textContent = 'request ' + key(r);
  const st = r.status || {};
  outcome.textContent = st.state ? st.state + (st.message ? ': ' + st.message : '') : '';
  outcome.className = st.state || '';
  plan.replaceChildren(r.plan ? renderPlan(r.plan, stepStates(r)) : document.createTextNode('(no plan yet)'));
  const failure = failureOf(r);
  document.getElementById('failure').replaceChildren(...failure.lines.map((text) => {
    const li = document.createElement('li');
    li.textContent = text;
    return li;
  }));
  highlight(state.selected, failure.parts);
  events.replaceChildren(...r.steps.filter((s) => !(s.state === 'running' && s.progress > 0)).map((s) => {
    const li = document.createElement('li');
    li.textContent = `${s.node_id} ${s.action || ''} ${s.state}${s.message ? ': ' + s.message : ''}`;
    return li;
  }));
}

// What went wrong in request r, where it happened: each failed step with the executor's
// reason, the request's failure reason, and each structured failure of its status (stage,
// robot, link, body, distance: tamp/failure.h) as a line; parts are the scene parts to
// highlight ({robot, link} for a robot link, {body} for an object or a static).
function failureOf(r) {
  const lines = [], parts = [];
  for (const s of r.steps) {
    if (s.state === 'failed') lines.push(`step ${s.node_id} ${s.action || ''} failed${s.message ? ': ' + s.message : ''}`);
  }
  const st = r.status || {};
  if (st.state === 'failed' || st.state === 'rejected') lines.push(`${st.state}: ${[st.reason, st.message].filter(Boolean).join(': ')}`);
  for (const f of st.failures || []) {
    const where = [f.robot && f.link ? `${f.robot} link ${f.link}` : f.robot, f.body ? 'hit ' + f.body : null,
                   f.distance_m !== undefined ? `distance ${f.distance_m} m` : null].filter(Boolean).join(', ');
    lines.push(`${f.stage} ${f.kind}${where ? ' (' + where + ')' : ''}: ${f.message}`);
    if (f.robot && f.link) parts.push({ robot: f.robot, link: f.link });
    // "static table", "object part2", "robot right link wrist_3_link"
    const body = (f.body || '').split(' ');
    if (body[0] === 'robot' && body[2] === 'link') parts.push({ robot: body[1], link: body.slice(3).join(' ') });
    else if (body.length > 1) parts.push({ body: body.slice(1).join(' ') });
  }
  return { lines, parts };
}

// --- the 3D view ------------------------------------------------------------------------------
// view3d.queue chains the selected request's step animations in the order the steps started.
const view3d = { module: null, stage: null, request: null, ready: false, scene: null, error: null,
                 queue: Promise.resolve(), pending: 0, played: [], highlighted: [] };
const query = (k) => {
  const [client, ...rest] = k.split('/');
  return 'client_id=' + encodeURIComponent(client) + '&request_id=' + encodeURIComponent(rest.join('/'));
};
function sceneStatus(text) { document.getElementById('scene-status').textContent = text; }

// Shows request k's scene (once per selection) and plays the steps it already ran at once.
async function show3d(k) {
  if (view3d.request === k) return;
  view3d.request = k;
  view3d.ready = false;
  view3d.scene = null;
  view3d.played = [];
  view3d.highlighted = [];
  try {
    if (!view3d.module) view3d.module = await import('./scene.js');
    const S = view3d.module;
    if (!view3d.stage) { view3d.stage = S.createStage(document.getElementById('viewport')); view3d.stage.loop(); }
    // The feed learns a request's scene from its submission, which may reach it a little
    // after the request's first status: a missing scene is asked for again a few times.
    let reply = null;
    for (let attempt = 0; attempt < 10 && view3d.request === k; ++attempt) {
      reply = await fetch('/api/scene?' + query(k));
      if (reply.status !== 404) break;
      await new Promise((r) => setTimeout(r, 300));
    }
    if (view3d.request !== k) return;
    S.clearScene(view3d.stage);
    if (!reply.ok) { sceneStatus(reply.status === 404 ? '(no 3D scene)' : 'error: ' + (await reply.text())); return; }
    view3d.scene = await reply.json();
    if (view3d.request !== k) return;
    S.buildScene(view3d.stage, view3d.scene);
    for (const p of view3d.stage.pieces) p.visible = false;  // the bodies only, as `kaboum view` starts
    S.frameScene(view3d.stage);
    sceneStatus(view3d.scene.name);
    view3d.ready = true;
    const r = state.requests.get(k);
    if (r) highlight(k, failureOf(r).parts);
    for (const step of (r ? r.steps : [])) follow(k, step, 0);
  } catch (e) {
    view3d.error = e.message;
    sceneStatus('error: ' + e.message);
  }
}

// Moves the robots along step `step`'s trajectory when it starts (secondsPerWaypoint: 0 for
// steps that ran before the scene showed).
function follow(k, step, secondsPerWaypoint = 0.01) {
  if (step.node_id === '__end__' || step.state !== 'running' || step.progress > 0) return;
  view3d.pending++;
  view3d.queue = view3d.queue.then(async () => {
    if (view3d.request !== k) return;
    const reply = await fetch('/api/step?' + query(k) + '&node=' + encodeURIComponent(step.node_id));
    if (!reply.ok) return;
    const data = await reply.json();
    if (view3d.request !== k) return;
    await view3d.module.playMotions(view3d.stage, data.motions.filter((m) => m.waypoints.length > 0),
                                    { secondsPerWaypoint });
    view3d.played.push(step.node_id);
  }).catch((e) => { view3d.error = e.message; }).finally(() => { view3d.pending--; });
}

// Colours the failure's parts of request k's scene red (the others as they were).
function highlight(k, parts) {
  const stage = view3d.stage;
  if (!stage || !view3d.ready || view3d.request !== k) return;
  const names = [...new Set(parts.map((p) => (p.body !== undefined ? p.body : p.robot + '/' + p.link)))];
  if (JSON.stringify(names) === JSON.stringify(view3d.highlighted)) return;
  for (const mesh of stage.meshes) {
    const group = mesh.parent;
    const hit = names.includes(group.name);
    if (mesh.userData.colour === undefined) mesh.userData.colour = mesh.material.color.getHex();
    mesh.material.color.setHex(hit ? 0xe02020 : mesh.userData.colour);
  }
  view3d.highlighted = names.filter((n) => stage.meshes.some((m) => m.parent.name === n));
  stage.invalidate();
}

function scene3d() {
  const stage = view3d.stage;
  return {
    request: view3d.request, ready: view3d.ready, scene: view3d.scene ? view3d.scene.name : null,
    error: view3d.error, pending: view3d.pending, played: view3d.played.slice(),
    highlighted: view3d.highlighted.slice(),
    robots: stage ? [...stage.robots].map(([name, r]) => ({
      name, links: r.links.map((l) => l.userData.link), joints: stage.joints[name].slice(),
    })) : [],
  };
}

window.kaboumLive = {
  get state() { return state; },
  summary: () => ({
    connected: state.connected, connections: state.connections, snapshots: state.snapshots,
    selected: state.selected,
    outcome: document.getElementById('outcome').textContent,
    failure: [...document.querySelectorAll('#failure li')].map((li) => li.textContent),
    running: [...document.querySelectorAll('#plan .running')].map((s) => s.dataset.node),
    requests: [...state.requests.values()].map((r) => ({
      client_id: r.client_id, request_id: r.request_id, status: r.status, plan: !!r.plan,
      steps: r.steps.map((s) => ({ node_id: s.node_id, state: s.state, progress: s.progress })),
    })),
  }),
  select: (k) => { state.selected = k; render(); },
  scene3d,
  // Resolves when the step animations queued so far have played.
  idle3d: async () => { while (view3d.pending > 0) await view3d.queue; return scene3d(); },
  linkPoses: (name) => view3d.module.linkPoses(view3d.stage, name),
  // Object `name`'s pose as the page shows it ({p, q}), null without it.
  objectPose: (name) => {
    const o = view3d.stage && view3d.stage.objects.get(name);
    return o ? { p: o.position.toArray(), q: o.quaternion.toArray() } : null;
  },
  drawn: () => (view3d.stage ? view3d.stage.drawn() : Promise.resolve()),
};
connect();
render();
