// The viewer page (see viewer_page.h). Plain ES2017 and the DOM, nothing fetched but this
// service's own endpoints. Conventions: T_wc camera-to-world with OpenCV camera axes (x right,
// y down, z forward), quaternion x y z w; the "up" axis of the top view is the map's thinnest
// extent unless the user picks one.
#include "viewer_page.h"

namespace odgs::runtime {

const char* viewer_page_html() {
  return R"ODGS(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>odgs map</title>
<link rel="icon" href="data:,">
<style>
body{font:13px system-ui,sans-serif;margin:0;background:#181a1f;color:#ddd}
header{padding:6px 10px;background:#22252b;display:flex;gap:18px;flex-wrap:wrap}
header b{color:#fff} main{display:flex;gap:10px;padding:10px;flex-wrap:wrap}
#top{background:#111;border:1px solid #333} #view{background:#000;border:1px solid #333;cursor:grab;user-select:none}
.panel{display:flex;flex-direction:column;gap:6px} label{margin-right:10px} #msg{color:#e88;min-height:1.2em}
</style></head><body>
<header id="status"><span>connecting…</span></header>
<main>
 <div class="panel">
  <canvas id="top" width="320" height="320" title="top view: cameras (grey), keyframes (yellow), you (red); click to move there"></canvas>
  <div>up axis <select id="up"><option value="auto">auto</option><option value="z">+z</option><option value="-z">-z</option>
   <option value="y">+y</option><option value="-y">-y</option><option value="x">+x</option><option value="-x">-x</option></select></div>
  <div id="pose"></div>
 </div>
 <div class="panel">
  <img id="view" width="640" height="400" alt="render" draggable="false">
  <div><label>camera <select id="model"><option value="pinhole">pinhole 90°</option><option value="erp">ERP 360°</option></select></label>
   <label>mode <select id="mode"><option value="fly">fly</option><option value="orbit">orbit</option></select></label>
   <label>output <select id="output"><option value="rgb">rgb</option><option value="depth16">depth</option><option value="alpha">alpha</option></select></label>
   <label title="pinhole views: each Gaussian's pinhole projection, or through an ERP render of 2x the view's pixels per radian (compact maps look better so; ~3x the time)">projection <select id="via"><option value="">service default</option><option value="0">direct</option><option value="2">via ERP</option></select></label></div>
  <div>drag: look (fly) or orbit · W A S D: move · Q E: down / up · wheel: forward / zoom</div>
  <div id="msg"></div>
 </div>
</main>
<script>
"use strict";
const V = {yaw: 0, pitch: 0, pos: [0, 0, 0], target: [0, 0, 0], dist: 3, up: [0, 0, 1], revision: 0,
           renderedRevision: 0, renders: 0, errors: 0, map: null, path: null, inFlight: false, dirty: false,
           lastPose: null, lastViaErp: "", placed: false};
window.odgsViewer = V;
const $ = id => document.getElementById(id);
const add = (a, b, s = 1) => a.map((v, i) => v + s * b[i]);
const cross = (a, b) => [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]];
const dot = (a, b) => a[0]*b[0] + a[1]*b[1] + a[2]*b[2];
const norm = a => { const n = Math.hypot(...a) || 1; return a.map(v => v / n); };
const AXES = {x: [1,0,0], y: [0,1,0], z: [0,0,1]};
function axis(s) { const v = AXES[s.replace('-', '')]; return s[0] === '-' ? v.map(x => -x) : v; }
// (e1, e2, up) right-handed: e1 the first world axis not along up.
function basis() {
  const u = V.up, e1 = Math.abs(u[0]) > 0.5 ? [0, 1, 0] : [1, 0, 0];
  return [e1, cross(u, e1)];
}
function forward() {
  const [e1, e2] = basis(), c = Math.cos(V.pitch);
  return add(add(e1.map(v => v * c * Math.cos(V.yaw)), e2, c * Math.sin(V.yaw)), V.up, Math.sin(V.pitch));
}
function cameraCentre() { return V.mode === 'orbit' ? add(V.target, forward(), -V.dist) : V.pos; }
// Rotation [right, down, forward] (columns) to a quaternion x y z w.
function quaternion(r, d, f) {
  const m = [[r[0], d[0], f[0]], [r[1], d[1], f[1]], [r[2], d[2], f[2]]];
  const t = m[0][0] + m[1][1] + m[2][2];
  let q;
  if (t > 0) { const s = Math.sqrt(t + 1) * 2; q = [(m[2][1]-m[1][2])/s, (m[0][2]-m[2][0])/s, (m[1][0]-m[0][1])/s, s/4]; }
  else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) { const s = Math.sqrt(1 + m[0][0] - m[1][1] - m[2][2]) * 2;
    q = [s/4, (m[0][1]+m[1][0])/s, (m[0][2]+m[2][0])/s, (m[2][1]-m[1][2])/s]; }
  else if (m[1][1] > m[2][2]) { const s = Math.sqrt(1 + m[1][1] - m[0][0] - m[2][2]) * 2;
    q = [(m[0][1]+m[1][0])/s, s/4, (m[1][2]+m[2][1])/s, (m[0][2]-m[2][0])/s]; }
  else { const s = Math.sqrt(1 + m[2][2] - m[0][0] - m[1][1]) * 2;
    q = [(m[0][2]+m[2][0])/s, (m[1][2]+m[2][1])/s, s/4, (m[1][0]-m[0][1])/s]; }
  return norm(q);
}
function pose() {
  const f = norm(forward()), r = norm(cross(f, V.up)), d = cross(f, r);
  return {t: cameraCentre(), q: quaternion(r, d, f)};
}
function request() {
  const p = pose(), W = $('view').width, H = $('view').height;
  const camera = $('model').value === 'erp' ? {model: 'erp', width: 2 * Math.round(Math.min(W, 2 * H) / 2)}
    : {model: 'pinhole', fx: W / 2, fy: W / 2, cx: W / 2, cy: H / 2, width: W, height: H};
  const req = {T_wc: p, camera, output: $('output').value};
  if (camera.model === 'pinhole' && $('via').value !== '') req.via_erp = Number($('via').value);
  return req;
}
function render() {
  if (!V.map) return;
  if (V.inFlight) { V.dirty = true; return; }
  V.inFlight = true; V.dirty = false;
  const body = request();
  fetch('/render', {method: 'POST', headers: {'Content-Type': 'application/json'}, body: JSON.stringify(body)})
    .then(async res => {
      if (!res.ok) throw new Error((await res.text()).trim());
      const rev = Number(res.headers.get('X-Odgs-Revision')), ms = res.headers.get('X-Odgs-Render-Ms');
      const url = URL.createObjectURL(await res.blob()), img = $('view'), old = img.src;
      img.src = url; if (old.startsWith('blob:')) URL.revokeObjectURL(old);
      img.dataset.revision = rev; V.renderedRevision = rev; V.renders++; V.lastPose = body.T_wc;
      V.lastViaErp = res.headers.get('X-Odgs-Via-Erp') || '';
      $('msg').textContent = ''; $('view').title = `revision ${rev}, ${Number(ms).toFixed(1)} ms`;
    })
    .catch(e => { V.errors++; $('msg').textContent = 'render: ' + e.message; })
    .finally(() => { V.inFlight = false; if (V.dirty) render(); drawTop(); showPose(); });
}
function showPose() {
  const p = pose(), f = x => x.toFixed(3);
  $('pose').textContent = `t ${p.t.map(f).join(' ')} · q ${p.q.map(f).join(' ')}`;
}
function autoUp() {
  if ($('up').value !== 'auto') return axis($('up').value);
  const ext = V.map.bounds_max.map((v, i) => v - V.map.bounds_min[i]);
  const k = ext.indexOf(Math.min(...ext));
  return [0, 0, 0].map((_, i) => (i === k ? 1 : 0));
}
function place() {  // the first view: at the first camera (or the map centre), level, along the path
  const c = V.map.bounds_min.map((v, i) => (v + V.map.bounds_max[i]) / 2);
  V.target = c; V.dist = Math.max(1, 0.6 * Math.hypot(...V.map.bounds_max.map((v, i) => v - V.map.bounds_min[i])));
  const cams = (V.path && V.path.frames) || [];
  V.pos = cams.length ? cams[0] : c;
  const [e1, e2] = basis();
  const dir = cams.length > 1 ? add(cams[Math.min(cams.length - 1, 5)], cams[0], -1) : add(c, V.pos, -1);
  V.yaw = Math.hypot(dot(dir, e1), dot(dir, e2)) > 1e-6 ? Math.atan2(dot(dir, e2), dot(dir, e1)) : 0;
  V.pitch = 0; V.placed = true;
}
function drawTop() {
  const cv = $('top'), g = cv.getContext('2d');
  g.fillStyle = '#111'; g.fillRect(0, 0, cv.width, cv.height);
  if (!V.map) return;
  const [e1, e2] = basis(), lo = V.map.bounds_min, hi = V.map.bounds_max;
  const corners = [];
  for (let i = 0; i < 8; i++) corners.push([i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]]);
  const us = corners.map(p => dot(p, e1)), vs = corners.map(p => dot(p, e2));
  const u0 = Math.min(...us), u1 = Math.max(...us), v0 = Math.min(...vs), v1 = Math.max(...vs);
  const s = 0.9 * Math.min(cv.width / Math.max(u1 - u0, 1e-6), cv.height / Math.max(v1 - v0, 1e-6));
  const px = p => [cv.width / 2 + s * (dot(p, e1) - (u0 + u1) / 2), cv.height / 2 - s * (dot(p, e2) - (v0 + v1) / 2)];
  V.topToWorld = (x, y) => { const a = (x - cv.width / 2) / s + (u0 + u1) / 2, b = -(y - cv.height / 2) / s + (v0 + v1) / 2;
    const h = dot(cameraCentre(), V.up); return add(add(e1.map(v => v * a), e2, b), V.up, h); };
  g.strokeStyle = '#444';  // the map's bounds
  g.strokeRect(cv.width / 2 - s * (u1 - u0) / 2, cv.height / 2 - s * (v1 - v0) / 2, s * (u1 - u0), s * (v1 - v0));
  const cams = (V.path && V.path.frames) || [];
  g.strokeStyle = '#888'; g.beginPath();
  cams.forEach((p, i) => { const [x, y] = px(p); i ? g.lineTo(x, y) : g.moveTo(x, y); }); g.stroke();
  g.fillStyle = '#fc3';
  ((V.path && V.path.keyframes) || []).forEach(p => { const [x, y] = px(p); g.fillRect(x - 2, y - 2, 4, 4); });
  const c = px(cameraCentre()), f = forward(), h = [dot(f, e1), -dot(f, e2)], n = Math.hypot(...h) || 1;
  g.strokeStyle = '#f44'; g.lineWidth = 2; g.beginPath(); g.moveTo(c[0], c[1]);
  g.lineTo(c[0] + 14 * h[0] / n, c[1] + 14 * h[1] / n); g.stroke(); g.lineWidth = 1;
  g.fillStyle = '#f44'; g.beginPath(); g.arc(c[0], c[1], 4, 0, 7); g.fill();
}
async function getJson(path) {
  const res = await fetch(path);
  if (res.status === 503) return null;  // nothing published yet
  if (!res.ok) throw new Error(path + ': ' + (await res.text()).trim());
  return res.json();
}
async function poll() {
  try {
    const st = await getJson('/status');
    const keys = ['phase', 'frames', 'tracking_state', 'fps', 'posed', 'keyframes', 'mapped', 'gaussians', 'num_gaussians', 'iterations', 'drops', 'revision'];
    $('status').innerHTML = keys.filter(k => st && k in st).map(k => {
      let v = st[k]; if (typeof v === 'number' && !Number.isInteger(v)) v = v.toFixed(1);
      if (typeof v === 'object') v = Object.entries(v).map(([a, b]) => a + ' ' + b).join(', ');
      return `<span>${k.replace('_', ' ')} <b>${v}</b></span>`; }).join('') || '<span>no map yet</span>';
    if (st && st.revision && st.revision !== V.revision) {
      V.map = await getJson('/map'); V.path = await getJson('/path'); V.revision = st.revision;
      if (V.map) { V.up = autoUp(); if (!V.placed) place(); render(); }
    }
  } catch (e) { $('msg').textContent = 'service: ' + e.message; }
  drawTop();
  setTimeout(poll, 1000);
}
let drag = null;
$('view').addEventListener('mousedown', e => { drag = [e.clientX, e.clientY]; e.preventDefault(); });
window.addEventListener('mouseup', () => { drag = null; });
window.addEventListener('mousemove', e => {
  if (!drag) return;
  const dx = e.clientX - drag[0], dy = e.clientY - drag[1]; drag = [e.clientX, e.clientY];
  const k = V.mode === 'orbit' ? -1 : 1;
  V.yaw -= k * dx * 0.005; V.pitch = Math.max(-1.45, Math.min(1.45, V.pitch - k * dy * 0.005));
  render();
});
$('view').addEventListener('wheel', e => {
  e.preventDefault();
  if (V.mode === 'orbit') V.dist = Math.max(0.1, V.dist * Math.exp(e.deltaY * 0.001));
  else V.pos = add(V.pos, forward(), -e.deltaY * 0.002);
  render();
}, {passive: false});
window.addEventListener('keydown', e => {
  if (e.target.tagName === 'SELECT') return;
  const step = V.map ? 0.02 * Math.hypot(...V.map.bounds_max.map((v, i) => v - V.map.bounds_min[i])) : 0.1;
  const f = forward(), r = norm(cross(f, V.up)), m = {w: f, s: f.map(v => -v), d: r, a: r.map(v => -v), e: V.up, q: V.up.map(v => -v)}[e.key.toLowerCase()];
  if (!m) return;
  if (V.mode === 'orbit') V.target = add(V.target, m, step); else V.pos = add(V.pos, m, step);
  render();
});
$('top').addEventListener('click', e => {
  if (!V.topToWorld) return;
  const r = $('top').getBoundingClientRect(), p = V.topToWorld(e.clientX - r.left, e.clientY - r.top);
  if (V.mode === 'orbit') V.target = p; else V.pos = p;
  render();
});
$('mode').addEventListener('change', () => {
  const c = cameraCentre(); V.mode = $('mode').value;
  if (V.mode === 'orbit') V.target = add(c, forward(), V.dist); else V.pos = c;
  render();
});
V.mode = 'fly';
['model', 'output', 'via'].forEach(id => $(id).addEventListener('change', render));
$('up').addEventListener('change', () => { if (V.map) { V.up = autoUp(); place(); render(); } });
poll();
</script></body></html>
)ODGS";
}

}  // namespace odgs::runtime
