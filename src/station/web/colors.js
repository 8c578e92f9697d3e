// Colours for the 3D views of the station's pages: the cloud by height (white clouds on one
// white trajectory were hard to read), the trajectory in one colour.
'use strict';
window.serdpColors = {
  // Per-point rgb from height along `up` ('-y': camera frames, y down), blue (low) to yellow
  // (high) over the 2nd..98th percentile, so a few outliers do not flatten the rest.
  height(pos, up) {
    const n = pos.length / 3, axis = up === 'z' ? 2 : 1, sign = up === '-y' ? -1 : 1;
    const out = new Uint8Array(n * 3);
    if (!n) return out;
    const h = new Float32Array(n);
    for (let i = 0; i < n; i++) h[i] = sign * pos[3 * i + axis];
    const s = Float32Array.from(h).sort();
    const lo = s[Math.floor(0.02 * (n - 1))], hi = s[Math.floor(0.98 * (n - 1))];
    const stops = [[40, 60, 200], [0, 170, 200], [60, 200, 90], [250, 220, 40]];
    for (let i = 0; i < n; i++) {
      const v = hi > lo ? Math.min(1, Math.max(0, (h[i] - lo) / (hi - lo))) : 0.5;
      const f = v * (stops.length - 1), k = Math.min(stops.length - 2, Math.floor(f)), w = f - k;
      for (let c = 0; c < 3; c++) out[3 * i + c] = stops[k][c] * (1 - w) + stops[k + 1][c] * w;
    }
    return out;
  },
  solid(n, rgb) {
    const out = new Uint8Array(n * 3);
    for (let i = 0; i < n; i++) out.set(rgb, 3 * i);
    return out;
  },
  trajectory: [255, 120, 255],  // magenta: apart from every height colour
};
