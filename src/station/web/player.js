// The player's page (serdp_player FILE --ui): GET /api/info once, then /api/seek?t= for every
// position of the timeline; the images come from the URLs the seek names (decoded for it).
// One seek at a time: while one is in flight the newest wanted time waits, so a slow decode
// shows fewer frames rather than a backlog. The probe's data-* attributes say what is shown.
'use strict';
const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get('token');
const withToken = (url) => (token ? url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token) : url);
const probe = $('probe');
const imgs = [$('cam0'), $('cam1'), $('fan')];
let info = null, view = null, busy = false, wanted = null, last = null;
const cloudColors = (c) => (window.serdpColors ? serdpColors.height(c, '-y') : null);
const trajColors = (n) => (window.serdpColors ? serdpColors.solid(n, serdpColors.trajectory) : null);
let play = null;  // {speed, t0, wall0} or {every: true}

function message(text, error) {
  $('message').textContent = text;
  $('message').className = error ? 'error' : '';
}

async function getJson(url) {
  const r = await fetch(withToken(url));
  const body = await r.json().catch(() => ({ ok: false, error: r.status + ' ' + r.statusText }));
  if (!r.ok) throw new Error(body.error || r.status);
  return body;
}

function load(img, url) {
  return new Promise((resolve) => {
    img.onload = () => resolve(true);
    img.onerror = () => resolve(false);
    img.src = withToken(url);
  });
}

async function show(t) {
  const s = await getJson('/api/seek?t=' + t.toFixed(9));
  probe.dataset.t = s.t;
  probe.dataset.seeks = Number(probe.dataset.seeks) + 1;
  const jobs = s.samples.map(async (x) => {
    const img = imgs[x.kind];
    if (x.image && img.dataset.index !== String(x.index)) {
      if (!(await load(img, x.image))) return;
    }
    img.dataset.index = x.index;
    img.dataset.pts = x.decoded_pts_ns;  // what the reader decoded for this image
    probe.dataset['pts' + x.kind] = x.decoded_pts_ns;
    $('cap' + x.kind).textContent = `#${x.index} at ${x.pts_s.toFixed(3)} s`;
  });
  await Promise.all(jobs);
  probe.dataset.shownT = s.t;
  probe.dataset.shown = Number(probe.dataset.shown) + 1;
  if (s.pose) markPose(s.pose);
  last = s;
  $('time').textContent = t.toFixed(3);
  if (!play || play.every) $('scrub').value = t;
  return s;
}

function markPose(p) {
  probe.dataset.poseIndex = p.index;
  $('slam-info').textContent = `${slamText()}; pose #${p.index} ` +
    `at ${p.t.toFixed(3)} s: (${p.position.map((v) => v.toFixed(3)).join(', ')})` + (view ? '' : ' (no three.js)');
  if (view) view.setLayer('pose', new Float32Array(p.position), new Uint8Array([255, 60, 40]), 'points', 10);
}

// Seeks to the newest wanted time, one request at a time.
async function pump() {
  if (busy || wanted === null) return;
  busy = true;
  const t = wanted;
  wanted = null;
  try {
    const s = await show(t);
    if (play && play.every) {
      if (s.next_s === undefined) stop();
      else wanted = s.next_s;
    }
  } catch (e) {
    message(String(e), true);
    stop();
  }
  busy = false;
  if (wanted !== null) pump();
}

function seek(t) {
  wanted = Math.max(0, Math.min(info.duration_s, t));
  pump();
}

function tick() {
  if (!play || play.every) return;
  const t = play.t0 + ((performance.now() - play.wall0) / 1000) * play.speed;
  $('scrub').value = Math.min(t, info.duration_s);
  if (t >= info.duration_s) {
    seek(info.duration_s);
    return stop();
  }
  if (!busy) seek(t);
  requestAnimationFrame(tick);
}

function start(speed) {
  const t0 = Number($('scrub').value) >= info.duration_s ? 0 : Number($('scrub').value);
  play = speed ? { speed, t0, wall0: performance.now() } : { every: true };
  probe.dataset.playing = speed || 'every';
  $('state').textContent = speed ? `playing ${speed}x` : 'playing every frame';
  $('state').className = 'state rec';
  if (speed) requestAnimationFrame(tick);
  else seek(t0);
}

function stop() {
  play = null;
  probe.dataset.playing = '0';
  $('state').textContent = 'paused';
  $('state').className = 'state paused';
}

function step(dir) {
  stop();
  const to = last && (dir > 0 ? last.next_s : last.previous_s);
  if (to !== undefined && to !== null) seek(to);
}

function slamText() {
  const s = info.slam;
  return `${s.poses} poses, ${s.cloud_points} cloud points` +
    (s.cloud_shown < s.cloud_points ? ` (${s.cloud_shown} shown)` : '') +
    (s.voxels_count ? `, ${s.voxels_count} occupied voxels (--fuse)` : '');
}

function showSlam() {
  const s = info.slam;
  probe.dataset.poses = s.poses;
  probe.dataset.cloudPoints = s.cloud_points;
  probe.dataset.voxels = s.voxels_count;
  if (!s.poses && !s.cloud_points && !s.voxels_count) return;
  $('slam').hidden = false;
  if (window.SerdpView && window.THREE) view = new SerdpView($('view3d'), { up: '-y' });
  if (view) {
    if (s.cloud_points) view.setLayer('cloud', new Float32Array(s.cloud), cloudColors(s.cloud), 'points', 1);
    if (s.poses) view.setLayer('trajectory', new Float32Array(s.trajectory), trajColors(s.poses), 'line');
    if (s.voxels_count) {  // serdp_recorder --fuse's occupied voxels
      view.setLayer('voxels', new Float32Array(s.voxels),
        window.serdpColors ? serdpColors.solid(s.voxels_count, [255, 140, 0]) : null, 'points', 2);
    }
    view.fit();
  }
  $('slam-info').textContent = slamText() + (view ? '' : ' (no three.js)');
}

async function main() {
  info = await getJson('/api/info');
  $('file').textContent = info.file;
  $('duration').textContent = info.duration_s.toFixed(3);
  $('scrub').max = info.duration_s;
  const names = ['left', 'right', 'sonar'];
  $('streams').textContent = info.streams.map((s) => `${s.role || names[s.kind]} ${s.count}`).join(', ');
  showSlam();
  $('scrub').oninput = () => { stop(); seek(Number($('scrub').value)); };
  $('play-1').onclick = () => start(1);
  $('play-2').onclick = () => start(2);
  $('play-max').onclick = () => start(0);
  $('pause').onclick = stop;
  $('step-fwd').onclick = () => step(1);
  $('step-back').onclick = () => step(-1);
  stop();
  seek(0);
}

// For scripts and tests: seek(t) and wait until the page shows it.
window.playerSeek = (t) => { stop(); $('scrub').value = t; seek(t); };
main().catch((e) => message('player: ' + e, true));
