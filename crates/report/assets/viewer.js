// uam: the animated 3-D view of a result page (inlined by uam-report's `viewer` module).
// Hand-written canvas 2-D drawing; no library, no network request: it works from file://.
// The data format and the controls are documented in crates/report/src/viewer/mod.rs.
(function () {
  'use strict';
  var SPEEDS = [0.25, 0.5, 1, 2, 4, 8];
  var MISSING = -32768; // a value that was not finite
  var NEAR = 0.05; // m, near clipping distance of the camera
  var FOV = 45 * Math.PI / 180; // vertical field of view
  var BG = '#fbfbfd';

  function el(tag, attrs, parent) {
    var e = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) {
      if (k === 'text') e.textContent = attrs[k];
      else e.setAttribute(k, attrs[k]);
    });
    if (parent) parent.appendChild(e);
    return e;
  }

  // Base64 of little-endian int16, frame-major, to values: offset + scale * q (NaN if missing).
  function decode(c, nch) {
    var bin = atob(c.data);
    var n = c.frames * nch;
    if (bin.length !== 2 * n) throw new Error('uam view: ' + c.name + ': data holds ' + bin.length + ' bytes, expected ' + 2 * n);
    var out = new Float64Array(n);
    for (var k = 0; k < n; k++) {
      var v = bin.charCodeAt(2 * k) | (bin.charCodeAt(2 * k + 1) << 8);
      if (v >= 32768) v -= 65536;
      var j = k % nch;
      out[k] = v === MISSING ? NaN : c.offset[j] + c.scale[j] * v;
    }
    return out;
  }

  function Series(c, nch) {
    this.name = c.name;
    this.color = c.color;
    this.status = c.status;
    this.t0 = c.t0;
    this.dt = c.dt;
    this.tLast = c.t_last;
    this.n = c.frames;
    this.payload = c.payload;
    this.nch = nch;
    this.values = decode(c, nch);
    this.visible = true;
  }
  Series.prototype.time = function (k) {
    return k < this.n - 1 ? this.t0 + k * this.dt : this.tLast;
  };
  // Index of the last frame at or before t (0 before the start).
  Series.prototype.index = function (t) {
    if (this.n < 2 || t <= this.t0) return 0;
    if (t >= this.time(this.n - 2)) return t >= this.tLast ? this.n - 1 : this.n - 2;
    return Math.min(this.n - 2, Math.max(0, Math.floor((t - this.t0) / this.dt)));
  };
  // The frame at time t, linearly interpolated, held at the ends.
  Series.prototype.sample = function (t) {
    var m = this.nch, f = new Float64Array(m), v = this.values;
    var k = this.index(t);
    if (k >= this.n - 1 || t <= this.t0) {
      for (var j = 0; j < m; j++) f[j] = v[k * m + j];
      return f;
    }
    var ta = this.time(k), tb = this.time(k + 1);
    var a = tb > ta ? Math.min(1, Math.max(0, (t - ta) / (tb - ta))) : 0;
    for (var i = 0; i < m; i++) f[i] = v[k * m + i] * (1 - a) + v[(k + 1) * m + i] * a;
    return f;
  };
  Series.prototype.payloadDrawn = function (t) {
    return !!this.payload && this.payload.mass > 0 && t >= this.payload.time;
  };

  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function mul(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function unit(a) { var n = Math.sqrt(dot(a, a)); return n > 0 ? mul(a, 1 / n) : [0, 0, 1]; }
  function finite(p) { return isFinite(p[0]) && isFinite(p[1]) && isFinite(p[2]); }

  // The camera orbits `target` at `dist` (m); azimuth from +x towards +y, elevation up.
  function projector(cam, w, h) {
    var ca = Math.cos(cam.az), sa = Math.sin(cam.az), ce = Math.cos(cam.el), se = Math.sin(cam.el);
    var eye = add(cam.target, [cam.dist * ce * ca, cam.dist * ce * sa, cam.dist * se]);
    var fwd = [-ce * ca, -ce * sa, -se], right = [-sa, ca, 0], up = [-se * ca, -se * sa, ce];
    var focal = 0.5 * h / Math.tan(FOV / 2);
    function toCam(p) { var d = sub(p, eye); return [dot(d, right), dot(d, up), dot(d, fwd)]; }
    function toScreen(c) { return [w / 2 + focal * c[0] / c[2], h / 2 - focal * c[1] / c[2], c[2]]; }
    return {
      focal: focal, right: right, up: up, toCam: toCam, toScreen: toScreen,
      point: function (p) { if (!finite(p)) return null; var c = toCam(p); return c[2] < NEAR ? null : toScreen(c); },
      // A segment clipped at the near plane, in screen coordinates (null if behind the camera).
      segment: function (a, b) {
        if (!finite(a) || !finite(b)) return null;
        var ca_ = toCam(a), cb = toCam(b);
        if (ca_[2] < NEAR && cb[2] < NEAR) return null;
        if (ca_[2] < NEAR || cb[2] < NEAR) {
          var s = (NEAR - ca_[2]) / (cb[2] - ca_[2]);
          var c = [ca_[0] + s * (cb[0] - ca_[0]), ca_[1] + s * (cb[1] - ca_[1]), NEAR];
          if (ca_[2] < NEAR) ca_ = c; else cb = c;
        }
        return [toScreen(ca_), toScreen(cb)];
      }
    };
  }

  function View(root) {
    var data = JSON.parse(root.querySelector('script.uam-view-data').textContent);
    if (data.format !== 'uam-view-1' && data.format !== 'uam-view-2') throw new Error('uam view: unknown data format ' + data.format);
    var self = this;
    this.root = root;
    this.data = data;
    this.geom = data.geometry;
    this.style = data.style;
    this.robot = data.format === 'uam-view-2' ? data.robot : null;
    var ch = {};
    data.channels.forEach(function (name, i) { ch[name] = i; });
    this.ch = ch;
    this.series = data.controllers.map(function (c) { return new Series(c, data.channels.length); });
    this.tStart = Math.min.apply(null, this.series.map(function (s) { return s.t0; }));
    this.tEnd = Math.max.apply(null, this.series.map(function (s) { return s.tLast; }));
    this.t = this.tStart;
    this.playing = false;
    this.speed = 1;
    this.bounds = this.sceneBounds();
    this.cam = { mode: 'follow', target: [0, 0, 0] };
    this.resetCamera();
    this.draws = 0;
    this.buildDom();
    this.draw();
    root.setAttribute('data-ready', 'true');
    window.uamViews = window.uamViews || [];
    window.uamViews.push({
      state: function () { return self.state(); },
      setTime: function (t) { self.setTime(t); },
      play: function () { self.play(); },
      pause: function () { self.pause(); },
      setSpeed: function (s) { self.setSpeed(s); }
    });
  }

  View.prototype.point = function (f, name) {
    var c = this.ch;
    return [f[c[name + '_x']], f[c[name + '_y']], f[c[name + '_z']]];
  };

  View.prototype.sceneBounds = function () {
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity], self = this;
    this.series.forEach(function (s) {
      for (var k = 0; k < s.n; k++) {
        var f = s.values.subarray(k * s.nch, (k + 1) * s.nch);
        [self.point(f, 'base'), self.point(f, 'ref')].forEach(function (p) {
          if (!finite(p)) return;
          for (var i = 0; i < 3; i++) { lo[i] = Math.min(lo[i], p[i]); hi[i] = Math.max(hi[i], p[i]); }
        });
      }
    });
    if (!isFinite(lo[0])) { lo = [-1, -1, 0]; hi = [1, 1, 1]; }
    lo[2] = Math.min(lo[2], 0);
    return { lo: lo, hi: hi };
  };

  View.prototype.resetCamera = function () {
    var st = this.style;
    this.cam.az = st.azimuth_deg * Math.PI / 180;
    this.cam.el = st.elevation_deg * Math.PI / 180;
    this.cam.dist = st.distance;
    this.cam.mode = 'follow';
    if (this.camSelect) this.camSelect.value = 'follow';
  };

  View.prototype.wholeFlight = function () {
    var b = this.bounds, c = mul(add(b.lo, b.hi), 0.5), d = sub(b.hi, b.lo);
    this.cam.target = c;
    this.cam.dist = Math.max(1.5, 0.8 * Math.sqrt(dot(d, d)) / Math.tan(FOV / 2));
    this.cam.mode = 'whole';
  };

  View.prototype.buildDom = function () {
    var self = this, root = this.root;
    var bar = el('div', { 'class': 'uam-view-bar' }, root);
    this.playBtn = el('button', { 'class': 'uam-play', type: 'button', text: 'Play' }, bar);
    this.slider = el('input', { 'class': 'uam-slider', type: 'range', min: String(this.tStart), max: String(this.tEnd), step: 'any', value: String(this.t), 'aria-label': 'time (s)' }, bar);
    this.timeOut = el('span', { 'class': 'uam-time' }, bar);
    var sp = el('label', { text: 'speed ' }, bar);
    this.speedSel = el('select', { 'class': 'uam-speed' }, sp);
    SPEEDS.forEach(function (s) {
      var o = el('option', { value: String(s), text: s + 'x' }, self.speedSel);
      if (s === 1) o.selected = true;
    });
    var cl = el('label', { text: 'camera ' }, bar);
    this.camSelect = el('select', { 'class': 'uam-camera' }, cl);
    [['follow', 'follow vehicle'], ['whole', 'whole flight'], ['free', 'free']].forEach(function (m) {
      el('option', { value: m[0], text: m[1] }, self.camSelect);
    });
    this.resetBtn = el('button', { 'class': 'uam-reset', type: 'button', text: 'reset view' }, bar);
    var sel = el('div', { 'class': 'uam-view-series' }, root);
    this.series.forEach(function (s) {
      var lab = el('label', {}, sel);
      var cb = el('input', { type: 'checkbox', 'class': 'uam-show' }, lab);
      cb.checked = true;
      el('span', { 'class': 'uam-swatch', style: 'background:' + s.color }, lab);
      lab.appendChild(document.createTextNode(s.name + (s.status === 'completed' ? '' : ' (' + s.status + ')')));
      cb.addEventListener('change', function () { s.visible = cb.checked; self.draw(); });
    });
    this.canvas = el('canvas', { 'class': 'uam-canvas', tabindex: '0', 'aria-label': '3-D view of the flight' }, root);
    var table = el('table', { 'class': 'uam-readout' }, root);
    var head = el('tr', {}, el('thead', {}, table));
    var heads = this.robot
      ? ['run', 'state', 'base x, y, z (m)', 'joints (deg, m)', 'thrusts u1..u' + this.robot.rotors.length + ' (N)']
      : ['controller', 'state', '|e_p| (mm)', 'e_x, e_y, e_z (mm)', 'e_psi (deg)', 'e_eta1, e_eta2 (deg)', 'thrusts u1..u4 (N)', 'payload'];
    heads.forEach(function (h) {
      el('th', { text: h }, head);
    });
    var body = el('tbody', {}, table);
    this.rows = this.series.map(function () { return el('tr', {}, body); });
    el('p', { 'class': 'uam-help', text: 'Drag to orbit, wheel to zoom, shift-drag (or right-drag) to pan, double-click to reset the view; with the view focused, space plays or pauses and the arrow keys step (shift: 1 s).' }, root);

    this.playBtn.addEventListener('click', function () { if (self.playing) self.pause(); else self.play(); });
    this.slider.addEventListener('input', function () { self.setTime(parseFloat(self.slider.value)); });
    this.speedSel.addEventListener('change', function () { self.setSpeed(parseFloat(self.speedSel.value)); });
    this.camSelect.addEventListener('change', function () {
      var m = self.camSelect.value;
      if (m === 'whole') self.wholeFlight(); else if (m === 'follow') { self.cam.mode = 'follow'; self.cam.dist = self.style.distance; } else self.cam.mode = 'free';
      self.draw();
    });
    this.resetBtn.addEventListener('click', function () { self.resetCamera(); self.draw(); });
    var cv = this.canvas, drag = null;
    cv.addEventListener('contextmenu', function (e) { e.preventDefault(); });
    cv.addEventListener('pointerdown', function (e) {
      drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
      if (cv.setPointerCapture) cv.setPointerCapture(e.pointerId);
    });
    cv.addEventListener('pointermove', function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        var pr = self.lastProjector;
        if (!pr) return;
        if (self.cam.mode !== 'free') { self.cam.target = self.currentTarget(); self.cam.mode = 'free'; self.camSelect.value = 'free'; }
        var k = self.cam.dist / pr.focal * (window.devicePixelRatio || 1);
        self.cam.target = add(self.cam.target, add(mul(pr.right, -dx * k), mul(pr.up, dy * k)));
      } else {
        self.cam.az -= dx * 0.008;
        self.cam.el = Math.max(-1.5, Math.min(1.5, self.cam.el + dy * 0.008));
      }
      self.draw();
    });
    var end = function () { drag = null; };
    cv.addEventListener('pointerup', end);
    cv.addEventListener('pointercancel', end);
    cv.addEventListener('wheel', function (e) {
      e.preventDefault();
      self.cam.dist = Math.max(0.3, Math.min(200, self.cam.dist * Math.exp(e.deltaY * 0.0015)));
      self.draw();
    }, { passive: false });
    cv.addEventListener('dblclick', function () { self.resetCamera(); self.draw(); });
    cv.addEventListener('keydown', function (e) {
      if (e.key === ' ') { e.preventDefault(); if (self.playing) self.pause(); else self.play(); }
      else if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
        e.preventDefault();
        var step = (e.shiftKey ? 1 : 1 / 30) * (e.key === 'ArrowRight' ? 1 : -1);
        self.setTime(self.t + step);
      }
    });
    window.addEventListener('resize', function () { self.draw(); });
  };

  View.prototype.setTime = function (t) {
    if (!isFinite(t)) return;
    this.t = Math.max(this.tStart, Math.min(this.tEnd, t));
    this.slider.value = String(this.t);
    this.draw();
  };
  View.prototype.setSpeed = function (s) {
    if (SPEEDS.indexOf(s) < 0) return;
    this.speed = s;
    this.speedSel.value = String(s);
    this.draw();
  };
  View.prototype.play = function () {
    var self = this;
    if (this.playing) return;
    if (this.t >= this.tEnd) this.t = this.tStart;
    this.playing = true;
    this.playBtn.textContent = 'Pause';
    var last = null;
    function tick(now) {
      if (!self.playing) return;
      if (last !== null) {
        self.t = Math.min(self.tEnd, self.t + (now - last) / 1000 * self.speed);
        self.slider.value = String(self.t);
        if (self.t >= self.tEnd) { self.pause(); self.draw(); return; }
        self.draw();
      }
      last = now;
      window.requestAnimationFrame(tick);
    }
    window.requestAnimationFrame(tick);
    this.root.setAttribute('data-playing', 'true');
  };
  View.prototype.pause = function () {
    this.playing = false;
    this.playBtn.textContent = 'Play';
    this.root.setAttribute('data-playing', 'false');
  };

  View.prototype.visibleSeries = function () { return this.series.filter(function (s) { return s.visible; }); };

  View.prototype.currentTarget = function () {
    if (this.cam.mode !== 'follow') return this.cam.target;
    var vis = this.visibleSeries();
    var s = vis.length ? vis[0] : this.series[0];
    var p = this.point(s.sample(this.t), 'base');
    return finite(p) ? p : this.cam.target;
  };

  View.prototype.thrustColor = function (u, lo, hi) {
    var cols = this.style.thrust_colors, g = this.geom;
    if (lo === undefined) { lo = g.thrust_min; hi = g.thrust_max; }
    var a = (u - lo) / Math.max(1e-9, hi - lo);
    if (!isFinite(a)) a = 0;
    var i = Math.max(0, Math.min(cols.length - 1, Math.floor(a * cols.length)));
    return cols[i];
  };

  View.prototype.state = function () {
    var self = this, t = this.t;
    return {
      t: t, playing: this.playing, speed: this.speed, camera: this.cam.mode, draws: this.draws,
      tStart: this.tStart, tEnd: this.tEnd,
      payloadDrawn: this.visibleSeries().some(function (s) { return s.payloadDrawn(t); }),
      controllers: this.series.map(function (s) {
        var f = s.sample(t);
        return { name: s.name, status: s.status, tEnd: s.tLast, payload: s.payload, visible: s.visible, payloadDrawn: s.payloadDrawn(t), base: self.point(f, 'base'), ee: self.point(f, 'ee') };
      })
    };
  };

  View.prototype.draw = function () {
    var cv = this.canvas, dpr = window.devicePixelRatio || 1;
    var cw = Math.max(320, cv.clientWidth || 900), chh = Math.round(cw * 0.56);
    var w = Math.round(cw * dpr), h = Math.round(chh * dpr);
    if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; cv.style.height = chh + 'px'; }
    var g = cv.getContext('2d');
    var px = dpr; // one CSS pixel
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.fillStyle = BG;
    g.fillRect(0, 0, w, h);
    if (this.cam.mode === 'follow') this.cam.target = this.currentTarget();
    var pr = projector(this.cam, w, h);
    this.lastProjector = pr;
    var self = this, t = this.t, vis = this.visibleSeries();
    this.drawGrid(g, pr, px);
    var frames = vis.map(function (s) { return s.sample(t); });
    var scenes = frames.map(function (f) { return self.scene(f); });
    vis.forEach(function (s, i) { self.drawShadow(g, pr, scenes[i], px); });
    if (vis.length) this.drawReference(g, pr, vis[0], px);
    vis.forEach(function (s, i) { self.drawTrail(g, pr, s, frames[i], px); });
    var prims = [];
    vis.forEach(function (s, i) { self.vehicle(prims, pr, s, scenes[i], px); });
    prims.sort(function (a, b) { return b.depth - a.depth; });
    prims.forEach(function (p) { p.draw(g); });
    this.drawOverlay(g, pr, w, h, px);
    this.updateReadout();
    this.draws += 1;
    var r = this.root;
    r.setAttribute('data-time', t.toFixed(3));
    r.setAttribute('data-payload-drawn', String(this.state().payloadDrawn));
    r.setAttribute('data-draws', String(this.draws));
  };

  // v with d decimals, without the sign of a negative zero.
  function fixed(v, d) {
    var s = v.toFixed(d);
    return /^-0\.?0*$/.test(s) ? s.slice(1) : s;
  }

  function line(g, seg, color, width, dash) {
    if (!seg) return;
    g.strokeStyle = color;
    g.lineWidth = width;
    g.setLineDash(dash || []);
    g.beginPath();
    g.moveTo(seg[0][0], seg[0][1]);
    g.lineTo(seg[1][0], seg[1][1]);
    g.stroke();
    g.setLineDash([]);
  }

  function polyline(g, pr, pts, color, width, dash) {
    g.strokeStyle = color;
    g.lineWidth = width;
    g.setLineDash(dash || []);
    g.beginPath();
    var open = false;
    for (var k = 1; k < pts.length; k++) {
      var s = pr.segment(pts[k - 1], pts[k]);
      if (!s) { open = false; continue; }
      if (!open) { g.moveTo(s[0][0], s[0][1]); open = true; }
      g.lineTo(s[1][0], s[1][1]);
    }
    g.stroke();
    g.setLineDash([]);
  }

  View.prototype.drawGrid = function (g, pr, px) {
    var b = this.bounds, step = this.style.grid_step;
    var x0 = Math.floor((b.lo[0] - 1) / step) * step, x1 = Math.ceil((b.hi[0] + 1) / step) * step;
    var y0 = Math.floor((b.lo[1] - 1) / step) * step, y1 = Math.ceil((b.hi[1] + 1) / step) * step;
    for (var x = x0; x <= x1 + 1e-9; x += step) line(g, pr.segment([x, y0, 0], [x, y1, 0]), '#dde1e6', px);
    for (var y = y0; y <= y1 + 1e-9; y += step) line(g, pr.segment([x0, y, 0], [x1, y, 0]), '#dde1e6', px);
  };

  View.prototype.drawShadow = function (g, pr, sc, px) {
    var flat = function (p) { return [p[0], p[1], 0]; };
    var b = sc.base;
    sc.rotors.forEach(function (r) { line(g, pr.segment(flat(b), flat(r.c)), '#c9cdd3', 2 * px); });
    sc.segments.forEach(function (s) { if (!s[2]) line(g, pr.segment(flat(s[0]), flat(s[1])), '#c9cdd3', 2 * px); });
    line(g, pr.segment(b, flat(b)), '#c9cdd3', px, [4 * px, 4 * px]);
  };

  View.prototype.drawReference = function (g, pr, s, px) {
    if (!('ref_x' in this.ch)) return;
    var pts = [];
    for (var k = 0; k < s.n; k++) pts.push(this.point(s.values.subarray(k * s.nch, (k + 1) * s.nch), 'ref'));
    polyline(g, pr, pts, '#8a8f98', 1.5 * px, [6 * px, 4 * px]);
  };

  View.prototype.drawTrail = function (g, pr, s, f, px) {
    var k1 = s.index(this.t), pts = [];
    for (var k = 0; k <= k1; k++) pts.push(this.point(s.values.subarray(k * s.nch, (k + 1) * s.nch), 'base'));
    pts.push(this.point(f, 'base'));
    g.globalAlpha = 0.85;
    polyline(g, pr, pts, s.color, 1.5 * px);
    g.globalAlpha = 1;
  };

  // What is drawn of a vehicle in frame f, in W (the same parts for both formats): the base,
  // link segments [from, to, mount], joints, end effector, payload centre, the visuals'
  // faces and spheres, the rotors (centre, disc vectors u and v, axis, thrust, colour).
  View.prototype.scene = function (f) {
    return this.robot ? this.sceneRobot(f) : this.scenePaper(f);
  };

  View.prototype.scenePaper = function (f) {
    var self = this, st = this.style, geom = this.geom;
    var base = this.point(f, 'base');
    var rotors = [1, 2, 3, 4].map(function (i) { return self.point(f, 'rotor' + i); });
    var xb = unit(sub(rotors[0], rotors[2])), yb = unit(sub(rotors[1], rotors[3])), zb = unit(cross(xb, yb));
    var j1 = this.point(f, 'joint1'), j2 = this.point(f, 'joint2'), ee = this.point(f, 'ee');
    return {
      base: base, segments: [[base, j1, true], [j1, j2, false], [j2, ee, false]], joints: [j1, j2], ee: ee,
      payload: add(ee, mul(sub(ee, j2), st.payload_radius / Math.max(1e-9, geom.link_lengths[1]))),
      faces: [], spheres: [],
      rotors: rotors.map(function (r, i) {
        var u = f[self.ch['thrust' + (i + 1)]];
        return { c: r, u: xb, v: yb, axis: zb, thrust: u, color: self.thrustColor(u) };
      })
    };
  };

  // The rotation matrix (rows) of a quaternion, normalized.
  function quatMatrix(w, x, y, z) {
    var n = Math.sqrt(w * w + x * x + y * y + z * z) || 1;
    w /= n; x /= n; y /= n; z /= n;
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]];
  }
  function mat(m, v) { return [dot(m[0], v), dot(m[1], v), dot(m[2], v)]; }
  function matmul(a, b) {
    return [0, 1, 2].map(function (i) { return [0, 1, 2].map(function (j) { return a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]; }); });
  }
  function col(m, j) { return [m[0][j], m[1][j], m[2][j]]; }

  View.prototype.sceneRobot = function (f) {
    var self = this, rb = this.robot, st = this.style, c = this.ch;
    var links = rb.links.map(function (l, k) {
      var p = k === 0 ? 'base' : 'link' + k;
      return { p: [f[c[p + '_x']], f[c[p + '_y']], f[c[p + '_z']]], r: quatMatrix(f[c[p + '_qw']], f[c[p + '_qx']], f[c[p + '_qy']], f[c[p + '_qz']]) };
    });
    var base = links[0].p, rB = links[0].r, ee = this.point(f, 'ee');
    var segments = [];
    links.forEach(function (l, i) {
      rb.links.forEach(function (m, k) { if (m.parent === i) segments.push([l.p, links[k].p, i === 0]); });
      if (rb.end_effector_link === i) segments.push([l.p, ee, i === 0]);
    });
    var d = sub(ee, links[rb.end_effector_link].p), dn = Math.sqrt(dot(d, d));
    var dir = dn > 1e-9 ? mul(d, 1 / dn) : [0, 0, -1];
    var faces = [], spheres = [];
    rb.visuals.forEach(function (v) { self.visualShapes(v, links[v.link], faces, spheres); });
    return {
      base: base, segments: segments, joints: links.slice(1).map(function (l) { return l.p; }), ee: ee,
      payload: add(ee, mul(dir, st.payload_radius)), faces: faces, spheres: spheres,
      rotors: rb.rotors.map(function (r, i) {
        var u = f[c['thrust' + (i + 1)]];
        var axis = unit(mat(rB, r.axis));
        var x = col(rB, 0);
        if (Math.abs(dot(x, axis)) > 0.9) x = col(rB, 1);
        var e1 = unit(sub(x, mul(axis, dot(x, axis))));
        return {
          c: add(base, mat(rB, r.position)), u: e1, v: cross(axis, e1), axis: axis, thrust: u,
          color: isFinite(u) ? self.thrustColor(u, r.thrust[0], r.thrust[1]) : '#c8ccd2'
        };
      })
    };
  };

  // A visual's faces (boxes, cylinders of 16 sides) or sphere, in W.
  View.prototype.visualShapes = function (v, link, faces, spheres) {
    if (!link) return;
    var rot = matmul(link.r, v.rotation), c = add(link.p, mat(link.r, v.position));
    var at = function (x, y, z) { return add(c, mat(rot, [x, y, z])); };
    var sh = v.shape;
    if (sh.type === 'sphere') { spheres.push([c, sh.radius]); return; }
    if (sh.type === 'box') {
      var h = mul(sh.size, 0.5);
      var corner = function (k) { return at((k & 1 ? 1 : -1) * h[0], (k & 2 ? 1 : -1) * h[1], (k & 4 ? 1 : -1) * h[2]); };
      [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]].forEach(function (q) { faces.push(q.map(corner)); });
      return;
    }
    var N = 16, ring = function (z) {
      var out = [];
      for (var k = 0; k < N; k++) { var a = 2 * Math.PI * k / N; out.push(at(sh.radius * Math.cos(a), sh.radius * Math.sin(a), z)); }
      return out;
    };
    var lo = ring(-sh.length / 2), hi = ring(sh.length / 2);
    for (var k = 0; k < N; k++) { var k1 = (k + 1) % N; faces.push([lo[k], lo[k1], hi[k1], hi[k]]); }
    faces.push(lo); faces.push(hi);
  };

  // The vehicle as primitives with a depth each, drawn back to front.
  View.prototype.vehicle = function (prims, pr, s, sc, px) {
    var st = this.style, geom = this.geom;
    var base = sc.base;
    if (!finite(base)) return;
    var width = function (wm, p) { var c = pr.toCam(p); return c[2] > NEAR ? Math.max(px, Math.min(14 * px, wm * pr.focal / c[2])) : px; };
    var depth = function (p) { return pr.toCam(p)[2]; };
    var seg = function (a, b, color, wm) {
      var m = mul(add(a, b), 0.5);
      prims.push({ depth: depth(m), draw: function (g) { g.lineCap = 'round'; line(g, pr.segment(a, b), color, width(wm, m)); g.lineCap = 'butt'; } });
    };
    var ball = function (p, rm, fill, stroke) {
      prims.push({
        depth: depth(p) - rm, draw: function (g) {
          var q = pr.point(p);
          if (!q) return;
          var r = Math.max(1.5 * px, rm * pr.focal / q[2]);
          g.beginPath(); g.arc(q[0], q[1], r, 0, 2 * Math.PI);
          g.fillStyle = fill; g.fill();
          if (stroke) { g.strokeStyle = stroke; g.lineWidth = px; g.stroke(); }
        }
      });
    };
    var polygon = function (pts, dep, fill, stroke) {
      prims.push({
        depth: dep, draw: function (g) {
          var q = pts.map(function (p) { return pr.point(p); });
          if (q.some(function (p) { return !p; })) return;
          g.beginPath();
          q.forEach(function (p, k) { if (k) g.lineTo(p[0], p[1]); else g.moveTo(p[0], p[1]); });
          g.closePath();
          g.globalAlpha = 0.55; g.fillStyle = fill; g.fill(); g.globalAlpha = 1;
          g.strokeStyle = stroke; g.lineWidth = px; g.stroke();
        }
      });
    };
    sc.segments.forEach(function (sg) {
      if (sg[2]) seg(sg[0], sg[1], '#7d8590', 0.010); else seg(sg[0], sg[1], s.color, 0.012);
    });
    sc.joints.forEach(function (j) { ball(j, 0.012, '#2b2b2b'); });
    ball(sc.ee, 0.009, '#2b2b2b');
    if (s.payloadDrawn(this.t)) ball(sc.payload, st.payload_radius, st.payload_color, '#000000');
    sc.faces.forEach(function (fc) {
      var c = mul(fc.reduce(function (a, p) { return add(a, p); }, [0, 0, 0]), 1 / fc.length);
      polygon(fc, depth(c), '#aab2bd', '#5a616b');
    });
    sc.spheres.forEach(function (sp) { ball(sp[0], sp[1], '#aab2bd', '#5a616b'); });
    sc.rotors.forEach(function (ro) {
      var r = ro.c, u = ro.thrust, col = ro.color;
      seg(base, r, '#33373d', 0.014);
      var disc = [];
      for (var k = 0; k < 24; k++) {
        var a = 2 * Math.PI * k / 24;
        disc.push(add(r, add(mul(ro.u, geom.rotor_radius * Math.cos(a)), mul(ro.v, geom.rotor_radius * Math.sin(a)))));
      }
      polygon(disc, depth(r), col, s.color);
      if (isFinite(u) && u > 0) {
        var tip = add(r, mul(ro.axis, u * st.arrow_per_newton));
        prims.push({
          depth: depth(tip) - 0.01, draw: function (g) {
            var sg = pr.segment(r, tip);
            if (!sg) return;
            line(g, sg, col, 2.5 * px);
            var dx = sg[1][0] - sg[0][0], dy = sg[1][1] - sg[0][1], n = Math.sqrt(dx * dx + dy * dy);
            if (n < 4 * px) return;
            var ux = dx / n, uy = dy / n, hl = Math.min(9 * px, 0.4 * n);
            g.beginPath();
            g.moveTo(sg[1][0], sg[1][1]);
            g.lineTo(sg[1][0] - hl * ux - 0.5 * hl * uy, sg[1][1] - hl * uy + 0.5 * hl * ux);
            g.lineTo(sg[1][0] - hl * ux + 0.5 * hl * uy, sg[1][1] - hl * uy - 0.5 * hl * ux);
            g.closePath(); g.fillStyle = col; g.fill();
          }
        });
      }
    });
    ball(base, 0.035, s.color, '#1b1b1b');
  };

  View.prototype.drawOverlay = function (g, pr, w, h, px) {
    var t = this.t;
    g.font = Math.round(14 * px) + 'px system-ui, sans-serif';
    g.fillStyle = '#1b1b1b';
    g.textBaseline = 'top';
    g.fillText('t = ' + t.toFixed(2) + ' s   ' + this.speed + 'x', 10 * px, 8 * px);
    var y = 30 * px;
    this.visibleSeries().forEach(function (s) {
      g.fillStyle = s.color;
      g.fillRect(10 * px, y + 2 * px, 12 * px, 12 * px);
      g.fillStyle = '#1b1b1b';
      var note = t > s.tLast ? '  (run ended at ' + s.tLast.toFixed(2) + ' s: ' + s.status + ')' : '';
      if (s.payloadDrawn(t)) note += '  payload ' + s.payload.mass.toFixed(3) + ' kg';
      g.fillText(s.name + note, 28 * px, y);
      y += 20 * px;
    });
    // Thrust colour bar.
    var cols = this.style.thrust_colors, bw = 10 * px, x0 = 10 * px, yb = h - 26 * px;
    cols.forEach(function (c, i) { g.fillStyle = c; g.fillRect(x0 + i * bw, yb, bw, 10 * px); });
    g.fillStyle = '#1b1b1b';
    g.textBaseline = 'bottom';
    var uniform = !this.robot || this.robot.rotors.every(function (r) { return r.thrust[0] === this.robot.rotors[0].thrust[0] && r.thrust[1] === this.robot.rotors[0].thrust[1]; }, this);
    g.fillText(uniform ? 'rotor thrust ' + this.geom.thrust_min + ' to ' + this.geom.thrust_max + ' N' : 'rotor thrust, each from its lower to its upper limit', x0, yb - 3 * px);
    // Axis triad: the directions of x, y, z of W on the screen.
    var ox = w - 45 * px, oy = h - 45 * px, L = 28 * px;
    [['x', [1, 0, 0], '#d55e00'], ['y', [0, 1, 0], '#009e73'], ['z', [0, 0, 1], '#0072b2']].forEach(function (a) {
      var dx = dot(a[1], pr.right), dy = dot(a[1], pr.up);
      line(g, [[ox, oy], [ox + L * dx, oy - L * dy]], a[2], 2 * px);
      g.fillStyle = a[2];
      g.textBaseline = 'middle';
      g.fillText(a[0], ox + (L + 8 * px) * dx - 4 * px, oy - (L + 8 * px) * dy);
    });
  };

  View.prototype.updateReadout = function () {
    var self = this, t = this.t, c = this.ch;
    this.timeOut.textContent = 't = ' + t.toFixed(2) + ' s';
    this.series.forEach(function (s, i) {
      var f = s.sample(t);
      var mm = function (v) { return fixed(1000 * v, 1); };
      var deg = function (v) { return fixed(180 / Math.PI * v, 2); };
      var ex = f[c.e_x], ey = f[c.e_y], ez = f[c.e_z];
      var state = t < s.t0 ? 'not started' : t > s.tLast ? 'ended at ' + s.tLast.toFixed(2) + ' s (' + s.status + ')' : 'flying';
      var cells = self.robot ? self.robotCells(s, f, state) : [s.name, state, mm(Math.sqrt(ex * ex + ey * ey + ez * ez)), [mm(ex), mm(ey), mm(ez)].join(', '), deg(f[c.e_psi]),
        deg(f[c.e_eta1]) + ', ' + deg(f[c.e_eta2]), [1, 2, 3, 4].map(function (k) { return fixed(f[c['thrust' + k]], 2); }).join(', '),
        s.payloadDrawn(t) ? s.payload.mass.toFixed(3) + ' kg since ' + s.payload.time.toFixed(2) + ' s' : (s.payload ? 'at ' + s.payload.time.toFixed(2) + ' s' : 'none')];
      var row = self.rows[i];
      while (row.firstChild) row.removeChild(row.firstChild);
      cells.forEach(function (v, j) {
        var td = el('td', { text: v }, row);
        if (j === 0) td.style.borderLeft = '6px solid ' + s.color;
        if (!s.visible) td.style.color = '#999';
      });
    });
  };

  // The read-out of a robot's run: base position, joints (deg, or m for a prismatic joint),
  // thrusts ('-' where not known).
  View.prototype.robotCells = function (s, f, state) {
    var c = this.ch, rb = this.robot;
    var num = function (v, d) { return isFinite(v) ? fixed(v, d) : '-'; };
    var joints = rb.joints.map(function (j, k) {
      var q = f[c['q' + (k + 1)]];
      return j.name + ' ' + (j.prismatic ? num(q, 3) + ' m' : num(180 / Math.PI * q, 1));
    }).join(', ') || 'none';
    var thrusts = rb.rotors.map(function (r, k) { return num(f[c['thrust' + (k + 1)]], 2); }).join(', ');
    return [s.name, state, [num(f[c.base_x], 3), num(f[c.base_y], 3), num(f[c.base_z], 3)].join(', '), joints, thrusts];
  };

  function init() {
    var roots = document.querySelectorAll('.uam-view');
    for (var i = 0; i < roots.length; i++) {
      if (roots[i].getAttribute('data-ready') === 'true') continue;
      try {
        new View(roots[i]);
      } catch (e) {
        roots[i].setAttribute('data-ready', 'error');
        el('p', { 'class': 'uam-view-error', text: String(e && e.message || e) }, roots[i]);
        throw e;
      }
    }
  }
  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', init);
  else init();
})();
