// The operator's page: previews and status over one WebSocket (/ws), controls as POSTs to
// /api/* (docs/station.md). The token, when the station needs one, rides on a cookie set with
// the page (and on ?token= in this page's address, passed along).
'use strict';
const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get('token');
const withToken = (url) => (token ? url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token) : url);
const probe = $('probe');
const seen = { cam0: new Set(), cam1: new Set(), fan: new Set() };
const kinds = ['cam0', 'cam1', 'fan'];

function hash(bytes) {  // FNV-1a: tells images apart for the probe
  let h = 0x811c9dc5;
  for (let i = 0; i < bytes.length; i += 7) h = Math.imul(h ^ bytes[i], 0x01000193) >>> 0;
  return h + ':' + bytes.length;
}

function showImage(kind, bytes) {
  const img = $(kind);
  const old = img.src;
  // naturalWidth is 0 while a new src decodes: the probe keeps the last decoded width.
  img.onload = () => { probe.dataset[kind + 'Width'] = img.naturalWidth; };
  img.src = URL.createObjectURL(new Blob([bytes], { type: 'image/jpeg' }));
  if (old.startsWith('blob:')) URL.revokeObjectURL(old);
  probe.dataset[kind] = Number(probe.dataset[kind]) + 1;
  seen[kind].add(hash(bytes));
  probe.dataset[kind + 'Distinct'] = seen[kind].size;
}

const mb = (b) => (b < 0 ? '?' : (b / 1e9).toFixed(1) + ' GB');

function showStatus(s) {
  const rec = $('rec');
  rec.textContent = s.stopping ? 'stopping' : s.recording ? 'REC' : s.running ? 'paused' : 'idle';
  rec.className = 'state ' + (s.recording ? 'rec' : 'paused');
  $('file').textContent = s.file || '(not recording yet)';
  $('duration').textContent = s.duration_s.toFixed(1);
  const frames = Object.entries(s.frames).map(([k, v]) => k + ' ' + v);
  $('frames').textContent = frames.length ? frames.join(', ') : '-';
  const drops = Object.entries(s.drops);
  $('drops').textContent = drops.length ? drops.map(([k, v]) => k + ' ' + v).join(', ') : '0';
  $('disk').textContent = mb(s.disk_free_bytes);
  const so = s.sonar;
  $('sonar-link').textContent = !so.enabled ? 'none' : so.connected ? 'connected ' + so.address : 'link lost';
  $('sonar-link').className = so.enabled && !so.connected ? 'state bad' : '';
  $('pings-rate').textContent = so.pings_per_s.toFixed(1);
  $('pings').textContent = so.pings_received;
  $('gaps').textContent = so.gaps;
  if (so.last_ping) {
    const p = so.last_ping;
    $('sonar-config').textContent = `${p.range_m.toFixed(2)} m, gain ${p.gain_percent.toFixed(0)} %, ` +
      `${p.beams} beams, ${p.bits}-bit, ${(p.frequency_hz / 1e6).toFixed(1)} MHz`;
  }
  const st = s.station;
  $('station-stats').textContent = `station: ${st.clients} page(s), ${st.ws_sent} sent, ${st.ws_dropped} dropped`;
  const total = Object.values(s.frames).reduce((a, b) => a + b, 0);
  if (Number(probe.dataset.firstFrames) < 0) {
    probe.dataset.firstFrames = total;
    probe.dataset.firstPings = so.pings_received;
  }
  probe.dataset.lastFrames = total;
  probe.dataset.lastPings = so.pings_received;
  probe.dataset.status = Number(probe.dataset.status) + 1;
}

let view = null;
const cloudColors = (c) => (window.serdpColors ? serdpColors.height(c, '-y') : null);
const trajColors = (n) => (window.serdpColors ? serdpColors.solid(n, serdpColors.trajectory) : null);
function showSlam(m) {
  $('slam').hidden = false;
  if (!view && window.SerdpView && window.THREE) view = new SerdpView($('view3d'), { up: '-y' });
  const first = !view || !view.layers.trajectory;
  if (view) {
    view.setLayer('trajectory', new Float32Array(m.trajectory), trajColors(m.trajectory.length / 3), 'line');
    if (m.cloud) view.setLayer('cloud', new Float32Array(m.cloud), cloudColors(m.cloud), 'points', 1);
    if (first || m.cloud) view.fit();
  }
  $('slam-info').textContent = `${m.poses} poses, ${m.fed} pairs tracked, ${m.skipped} skipped for SLAM, health ${m.health}` +
    (m.cloud_points !== undefined ? `, ${m.cloud_points} points` : '') + (view ? '' : ' (no three.js)');
  probe.dataset.slamPoses = m.poses;
  probe.dataset.slamHealth = m.health;
  if (m.cloud_points !== undefined) probe.dataset.slamPoints = m.cloud_points;
  probe.dataset.slamUpdates = Number(probe.dataset.slamUpdates) + 1;
}

// --fuse: the occupied voxels of the sonar fusion (orange, 2 px: the cloud stays visible).
function showFusion(m) {
  if (view) {
    const n = m.voxels.length / 3;
    view.setLayer('voxels', new Float32Array(m.voxels),
      window.serdpColors ? serdpColors.solid(n, [255, 140, 0]) : null, 'points', 2);
  }
  $('fusion-info').textContent = `fusion: ${m.occupied} occupied voxels of ${m.voxel_m * 100} cm, ` +
    `${m.pings_fused} pings fused (${m.pings_skipped} not taken, ${m.pings_without_pose} without a pose)`;
  probe.dataset.fusionVoxels = m.occupied;
  probe.dataset.fusionPings = m.pings_fused;
  probe.dataset.fusionUpdates = Number(probe.dataset.fusionUpdates) + 1;
}

function message(text, error) {
  $('message').textContent = text;
  $('message').className = error ? 'error' : '';
}

async function post(path, params) {
  const q = new URLSearchParams(params).toString();
  try {
    const r = await fetch(withToken(path + '?' + q), { method: 'POST' });
    const body = await r.json().catch(() => ({ ok: false, error: r.status + ' ' + r.statusText }));
    if (!body.ok) message(body.error, true);
    else message(path.slice(5) + ': ' + (body.sent ? 'sent ' + body.sent : body.config || body.action || 'ok'), false);
    return body;
  } catch (e) {
    message(String(e), true);
    return { ok: false };
  }
}

function connect() {
  const ws = new WebSocket(withToken(`ws://${location.host}/ws`));
  ws.binaryType = 'arraybuffer';
  ws.onopen = () => { $('link').textContent = 'page: live'; $('link').className = 'state'; };
  ws.onclose = () => {
    $('link').textContent = 'page: disconnected (retrying)';
    $('link').className = 'state bad';
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data === 'string') {
      const m = JSON.parse(ev.data);
      return m.type === 'slam' ? showSlam(m) : m.type === 'fusion' ? showFusion(m) : showStatus(m);
    }
    const bytes = new Uint8Array(ev.data);
    if (bytes.length > 1 && bytes[0] < kinds.length) showImage(kinds[bytes[0]], bytes.subarray(1));
  };
}

async function buildControls() {
  const r = await fetch(withToken('/api/controls'));
  const c = await r.json();
  const rows = $('camera-rows');
  for (const p of c.camera) {
    const row = document.createElement('div');
    const button = document.createElement('button');
    button.textContent = p.name.replace(/_/g, ' ');
    const inputs = p.elements.map((e) => {
      const i = document.createElement('input');
      i.type = 'number';
      i.min = e.min;
      i.max = e.max;
      i.step = p.kind === 'fixed16' ? 0.01 : 1;
      i.value = Math.max(e.min, Math.min(e.max, p.name === 'white_balance' && !e.name.includes('tint') ? 5600 : 0));
      i.title = `${e.name || p.title}: ${e.min} .. ${e.max}`;
      i.id = `cam-${p.name}-${e.name || 'value'}`;
      return i;
    });
    button.onclick = () => {
      const params = { camera: $('camera-dest').value, control: p.name };
      if (inputs[0]) params.value = inputs[0].value;
      if (inputs[1]) params.tint = inputs[1].value;
      post('/api/camera', params);
    };
    row.append(button, ...inputs, ' ' + p.title);
    rows.append(row);
  }
  for (const rate of c.sonar.ping_rates) $('sonar-rate').append(new Option(rate, rate, rate === 'normal', rate === 'normal'));
}

$('record-start').onclick = () => post('/api/record', { action: 'start' });
$('record-pause').onclick = () => post('/api/record', { action: 'pause' });
$('record-stop').onclick = () => post('/api/record', { action: 'stop' });
$('sonar-apply').onclick = () => post('/api/sonar', {
  range_m: $('sonar-range').value, gain_percent: $('sonar-gain').value, ping_rate: $('sonar-rate').value,
  freq: $('sonar-freq').value, data_bits: $('sonar-bits').value,
});
buildControls().catch((e) => message('controls: ' + e, true));
connect();
