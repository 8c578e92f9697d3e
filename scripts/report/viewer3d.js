// serdp 3D view: point clouds, voxel models and trajectories in three.js (Debian libjs-three),
// with its own small orbit controls (drag: orbit, right-drag or shift-drag: pan, wheel: zoom).
// One view, two uses: the demo report (scripts/report) and the operator's station page (issue
// 18), which replaces a layer with setLayer() each time the model grows. Without WebGL it draws
// the same camera's projection on a 2D canvas, so the page still shows the model.
(function (global) {
  'use strict';
  const THREE = global.THREE;

  function decodeBase64(b64) {
    const s = atob(b64);
    const out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; ++i) out[i] = s.charCodeAt(i);
    return out;
  }
  function f32(b64) {
    const u8 = decodeBase64(b64);
    return new Float32Array(u8.buffer, u8.byteOffset, u8.byteLength / 4);
  }

  function webglAvailable() {
    try {
      const c = document.createElement('canvas');
      return !!(c.getContext('webgl') || c.getContext('experimental-webgl'));
    } catch (e) {
      return false;
    }
  }

  // container: an element with a size. options.up: 'z' (default), 'y' or '-y' (camera frames).
  function SerdpView(container, options) {
    options = options || {};
    this.container = container;
    this.layers = {};  // name -> {object, positions, colors, kind, size, visible}
    this.order = [];
    this.background = options.background || 0x101418;
    const w = container.clientWidth || 640, h = container.clientHeight || 420;
    this.camera = new THREE.PerspectiveCamera(50, w / h, 0.001, 1000);
    const up = {z: [0, 0, 1], y: [0, 1, 0], '-y': [0, -1, 0]}[options.up || 'z'] || [0, 0, 1];
    this.camera.up.set(up[0], up[1], up[2]);
    // Orbit state around `target`, in a frame where the up axis is +y (as three's OrbitControls).
    this.toYUp = new THREE.Quaternion().setFromUnitVectors(this.camera.up, new THREE.Vector3(0, 1, 0));
    this.fromYUp = this.toYUp.clone().inverse();
    this.target = new THREE.Vector3();
    this.radius = 1;
    this.theta = 0.6;
    this.phi = 1.0;
    this.gl = webglAvailable();
    if (this.gl) {
      this.scene = new THREE.Scene();
      this.scene.background = new THREE.Color(this.background);
      // preserveDrawingBuffer: drawnPixels() reads back what was drawn (tests, screenshots).
      this.renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
      this.renderer.setPixelRatio(global.devicePixelRatio || 1);
      this.renderer.setSize(w, h);
      this.canvas = this.renderer.domElement;
    } else {
      this.canvas = document.createElement('canvas');
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this.canvas.style.display = 'block';
    container.appendChild(this.canvas);
    this.panel = document.createElement('div');
    this.panel.style.cssText = 'position:absolute;left:8px;top:6px;color:#ddd;font:12px sans-serif;' +
        'background:rgba(0,0,0,.45);padding:4px 8px;border-radius:4px';
    container.appendChild(this.panel);
    this._controls();
    this._pending = false;
    const self = this;
    global.addEventListener('resize', function () { self.resize(); });
  }

  // Replaces (or adds) a layer. positions: Float32Array xyz; colors: Uint8Array rgb or null;
  // kind: 'points' | 'line'; size: point size in pixels.
  SerdpView.prototype.setLayer = function (name, positions, colors, kind, size, visible) {
    const old = this.layers[name];
    if (old && old.object) {
      this.scene.remove(old.object);
      old.object.geometry.dispose();
      old.object.material.dispose();
    }
    const layer = {positions: positions, colors: colors, kind: kind || 'points', size: size || 2,
                   visible: visible !== undefined ? visible : (old ? old.visible : true), object: null};
    if (this.gl) {
      const g = new THREE.BufferGeometry();
      const set = g.setAttribute ? 'setAttribute' : 'addAttribute';
      g[set]('position', new THREE.BufferAttribute(positions, 3));
      if (colors) g[set]('color', new THREE.BufferAttribute(colors, 3, true));
      const vc = colors ? THREE.VertexColors : THREE.NoColors;
      const obj = layer.kind === 'line' ?
          new THREE.Line(g, new THREE.LineBasicMaterial({vertexColors: vc})) :
          new THREE.Points(g, new THREE.PointsMaterial({size: layer.size, sizeAttenuation: false, vertexColors: vc}));
      obj.visible = layer.visible;
      this.scene.add(obj);
      layer.object = obj;
    }
    if (!old) this.order.push(name);
    this.layers[name] = layer;
    this._panel();
    this.requestRender();
  };

  SerdpView.prototype.setVisible = function (name, on) {
    const l = this.layers[name];
    if (!l) return;
    l.visible = on;
    if (l.object) l.object.visible = on;
    this.requestRender();
  };

  SerdpView.prototype.pointCount = function () {
    let n = 0;
    for (const k of this.order) if (this.layers[k].visible) n += this.layers[k].positions.length / 3;
    return n;
  };

  // Frames every visible layer: the box of the 2-98 % quantiles on each axis, so that a few
  // stray points (SLAM outliers) do not shrink the model to a dot.
  SerdpView.prototype.fit = function () {
    const axes = [[], [], []];
    for (const k of this.order) {
      const l = this.layers[k];
      if (!l.visible) continue;
      const p = l.positions, n = p.length / 3, step = Math.max(1, Math.floor(n / 20000));
      for (let i = 0; i < n; i += step) for (let a = 0; a < 3; ++a) axes[a].push(p[3 * i + a]);
    }
    if (!axes[0].length) return;
    const lo = [], hi = [];
    for (let a = 0; a < 3; ++a) {
      const v = axes[a].sort(function (x, y) { return x - y; });
      lo.push(v[Math.floor(0.02 * (v.length - 1))]);
      hi.push(v[Math.ceil(0.98 * (v.length - 1))]);
    }
    const box = new THREE.Box3(new THREE.Vector3(lo[0], lo[1], lo[2]), new THREE.Vector3(hi[0], hi[1], hi[2]));
    const s = box.getBoundingSphere(new THREE.Sphere());
    this.target.copy(s.center);
    this.radius = Math.max(1e-3, s.radius) / Math.sin((this.camera.fov * Math.PI) / 360) * 1.05;
    this.camera.near = this.radius / 1000;
    this.camera.far = this.radius * 20;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  };

  SerdpView.prototype.resize = function () {
    const w = this.container.clientWidth, h = this.container.clientHeight;
    if (!w || !h) return;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    if (this.gl) this.renderer.setSize(w, h);
    else {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this.requestRender();
  };

  SerdpView.prototype.requestRender = function () {
    if (this._pending) return;
    this._pending = true;
    const self = this;
    global.requestAnimationFrame(function () {
      self._pending = false;
      self.render();
    });
  };

  SerdpView.prototype._place = function () {
    const sp = new THREE.Spherical(this.radius, this.phi, this.theta);
    const off = new THREE.Vector3().setFromSpherical(sp).applyQuaternion(this.fromYUp);
    this.camera.position.copy(this.target).add(off);
    this.camera.lookAt(this.target);
    this.camera.updateMatrixWorld();
  };

  SerdpView.prototype.render = function () {
    this._place();
    if (this.gl) {
      this.renderer.render(this.scene, this.camera);
      return;
    }
    const ctx = this.canvas.getContext('2d');
    const w = this.canvas.width, h = this.canvas.height;
    ctx.fillStyle = '#' + this.background.toString(16).padStart(6, '0');
    ctx.fillRect(0, 0, w, h);
    const v = new THREE.Vector3();
    for (const k of this.order) {
      const l = this.layers[k];
      if (!l.visible) continue;
      const p = l.positions, c = l.colors, n = p.length / 3;
      ctx.beginPath();
      for (let i = 0; i < n; ++i) {
        v.set(p[3 * i], p[3 * i + 1], p[3 * i + 2]).project(this.camera);
        if (v.z < -1 || v.z > 1) continue;
        const x = (v.x + 1) * 0.5 * w, y = (1 - v.y) * 0.5 * h;
        if (l.kind === 'line') {
          if (i === 0) ctx.moveTo(x, y);
          else ctx.lineTo(x, y);
        } else {
          ctx.fillStyle = c ? 'rgb(' + c[3 * i] + ',' + c[3 * i + 1] + ',' + c[3 * i + 2] + ')' : '#ddd';
          ctx.fillRect(x, y, l.size, l.size);
        }
      }
      if (l.kind === 'line') {
        ctx.strokeStyle = c ? 'rgb(' + c[0] + ',' + c[1] + ',' + c[2] + ')' : '#fff';
        ctx.stroke();
      }
    }
  };

  // Pixels that differ from the background in the last frame (0 = nothing drawn).
  SerdpView.prototype.drawnPixels = function () {
    this.render();
    const w = this.canvas.width, h = this.canvas.height;
    let px;
    if (this.gl) {
      const gl = this.renderer.getContext();
      px = new Uint8Array(w * h * 4);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    } else {
      px = this.canvas.getContext('2d').getImageData(0, 0, w, h).data;
    }
    const br = (this.background >> 16) & 255, bg = (this.background >> 8) & 255, bb = this.background & 255;
    let n = 0;
    for (let i = 0; i < px.length; i += 4)
      if (Math.abs(px[i] - br) + Math.abs(px[i + 1] - bg) + Math.abs(px[i + 2] - bb) > 24) ++n;
    return n;
  };

  SerdpView.prototype._panel = function () {
    const self = this;
    this.panel.textContent = '';
    for (const k of this.order) {
      const lab = document.createElement('label');
      lab.style.marginRight = '10px';
      const cb = document.createElement('input');
      cb.type = 'checkbox';
      cb.checked = this.layers[k].visible;
      cb.addEventListener('change', function () { self.setVisible(k, cb.checked); });
      lab.appendChild(cb);
      lab.appendChild(document.createTextNode(' ' + k + ' (' + this.layers[k].positions.length / 3 + ')'));
      this.panel.appendChild(lab);
    }
    const reset = document.createElement('button');
    reset.textContent = 'fit';
    reset.addEventListener('click', function () { self.fit(); });
    this.panel.appendChild(reset);
  };

  SerdpView.prototype._controls = function () {
    const self = this, el = this.canvas;
    let mode = null, lx = 0, ly = 0;
    el.addEventListener('contextmenu', function (e) { e.preventDefault(); });
    el.addEventListener('pointerdown', function (e) {
      mode = e.button === 2 || e.shiftKey ? 'pan' : 'orbit';
      lx = e.clientX;
      ly = e.clientY;
      if (el.setPointerCapture) el.setPointerCapture(e.pointerId);
    });
    el.addEventListener('pointerup', function () { mode = null; });
    el.addEventListener('pointermove', function (e) {
      if (!mode) return;
      const dx = e.clientX - lx, dy = e.clientY - ly, h = el.clientHeight || 400;
      lx = e.clientX;
      ly = e.clientY;
      if (mode === 'orbit') {
        self.theta -= (2 * Math.PI * dx) / h;
        self.phi = Math.min(Math.PI - 0.01, Math.max(0.01, self.phi - (2 * Math.PI * dy) / h));
      } else {
        const k = (2 * self.radius * Math.tan((self.camera.fov * Math.PI) / 360)) / h;
        const right = new THREE.Vector3().setFromMatrixColumn(self.camera.matrix, 0);
        const up = new THREE.Vector3().setFromMatrixColumn(self.camera.matrix, 1);
        self.target.addScaledVector(right, -dx * k).addScaledVector(up, dy * k);
      }
      self.requestRender();
    });
    el.addEventListener('wheel', function (e) {
      e.preventDefault();
      self.radius *= Math.exp(e.deltaY * 0.001);
      self.requestRender();
    }, {passive: false});
  };

  SerdpView.decodeF32 = f32;
  SerdpView.decodeU8 = decodeBase64;
  global.SerdpView = SerdpView;

  // The report: one view per entry of `views` ({key: {up, layers: [{name, kind, size, visible,
  // positions: base64 f32, colors: base64 u8}]}}) into #view-<key>; then #status says what was
  // drawn (data-state="ready"), or data-state="error" with the first script error.
  const status = function (state, text) {
    const s = document.getElementById('status');
    if (!s || s.dataset.state === 'error') return;
    s.dataset.state = state;
    s.textContent = text;
  };
  global.addEventListener('error', function (e) { status('error', 'script error: ' + e.message); });
  global.SerdpReport = {
    views: {},
    start: function (views) {
      const parts = [];
      try {
        for (const key of Object.keys(views || {})) {
          const el = document.getElementById('view-' + key);
          if (!el) continue;
          const v = new SerdpView(el, {up: views[key].up});
          for (const l of views[key].layers)
            v.setLayer(l.name, f32(l.positions), decodeBase64(l.colors), l.kind, l.size, l.visible);
          v.fit();
          this.views[key] = v;
          parts.push(key + ': ' + v.pointCount() + ' points, ' + v.drawnPixels() + ' px drawn');
        }
        status('ready', '3D views drawn (' + (this.views[Object.keys(this.views)[0]] &&
            this.views[Object.keys(this.views)[0]].gl ? 'WebGL' : '2D canvas') + ') - ' + parts.join('; '));
      } catch (e) {
        status('error', 'script error: ' + e.message);
      }
    },
  };
})(window);
