// lsd_slam_cli --ui: the SLAM's trajectory and keyframe cloud as they grow, pushed over /ws
// ("slam" messages, docs/station.md). The newest pose is marked. When the run ends the last
// message says "done" and the server goes away; the page keeps what it has.
'use strict';
const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get('token');
const withToken = (url) => (token ? url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token) : url);
const probe = $('probe');
let view = null, done = false;
const cloudColors = (c) => (window.serdpColors ? serdpColors.height(c, '-y') : null);
const trajColors = (n) => (window.serdpColors ? serdpColors.solid(n, serdpColors.trajectory) : null);

function state(text, cls) {
  $('state').textContent = text;
  $('state').className = 'state ' + cls;
}

function show(m) {
  if (!view && window.SerdpView && window.THREE) view = new SerdpView($('view3d'), { up: '-y' });
  const first = !view || !view.layers.trajectory;
  const tr = m.trajectory;
  if (view) {
    view.setLayer('trajectory', new Float32Array(tr), trajColors(tr.length / 3), 'line');
    if (m.cloud) view.setLayer('cloud', new Float32Array(m.cloud), cloudColors(m.cloud), 'points', 1);
    if (tr.length >= 3)
      view.setLayer('pose', new Float32Array(tr.slice(tr.length - 3)), new Uint8Array([255, 60, 40]), 'points', 10);
    if (first || m.cloud) view.fit();
  }
  $('input').textContent = m.input;
  $('read').textContent = m.read;
  $('total').textContent = m.total > 0 ? m.total : '?';
  $('time').textContent = m.t.toFixed(3);
  $('fed').textContent = m.fed;
  $('skipped').textContent = m.skipped;
  $('dropped').textContent = m.dropped_by_slam;
  $('health').textContent = m.health;
  probe.dataset.health = m.health;
  $('poses').textContent = m.poses;
  if (m.cloud_points !== undefined) $('points').textContent = m.cloud_points;
  const pose = tr.length >= 3 ? tr.slice(tr.length - 3) : null;
  $('slam-info').textContent = (pose ? `newest pose at ${m.last_t.toFixed(3)} s: (${pose.map((v) => v.toFixed(3)).join(', ')})`
    : 'no pose yet') + (view ? '' : ' (no three.js: no 3D view)');
  probe.dataset.updates = Number(probe.dataset.updates) + 1;
  probe.dataset.poses = m.poses;
  probe.dataset.read = m.read;
  if (m.cloud_points !== undefined) probe.dataset.points = m.cloud_points;
  if (pose) probe.dataset.pose = pose.join(',');
  if (m.done) {
    done = true;
    probe.dataset.done = 1;
    state('finished', 'paused');
  } else {
    state('processing', 'rec');
  }
}

function connect() {
  const ws = new WebSocket(withToken(`ws://${location.host}/ws`));
  ws.onopen = () => { probe.dataset.connected = 1; if (!done) state('processing', 'rec'); };
  ws.onclose = () => {
    probe.dataset.connected = 0;
    if (done) return;  // the run ended: keep the last view
    state('disconnected (retrying)', 'bad');
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data !== 'string') return;
    const m = JSON.parse(ev.data);
    if (m.type === 'slam') show(m);
  };
}

connect();
