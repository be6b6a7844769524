// Glide's animation viewer: draws a mechanism's bodies (convex hulls or inertia ellipsoids) from logged
// poses on a 2D canvas (painter's algorithm, flat shading), with play/pause, a time slider, playback speed,
// orbit/zoom/pan, the traced path against the reference, and the current time and tracking error.
// No network, no libraries. `new GlideViewer(root, data)`; `window.glideViewer` is the last one made.
(function () {
  'use strict';

  function rotate(q, v) {
    // q = [w, x, y, z] (unit), v = [x, y, z]: v + 2 w (u × v) + 2 u × (u × v).
    var w = q[0], x = q[1], y = q[2], z = q[3];
    var tx = 2 * (y * v[2] - z * v[1]);
    var ty = 2 * (z * v[0] - x * v[2]);
    var tz = 2 * (x * v[1] - y * v[0]);
    return [
      v[0] + w * tx + (y * tz - z * ty),
      v[1] + w * ty + (z * tx - x * tz),
      v[2] + w * tz + (x * ty - y * tx)
    ];
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { var l = Math.sqrt(dot(a, a)) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }

  // A unit sphere: vertices and triangles (counter-clockwise from outside).
  function sphere(nlat, nlon) {
    var v = [[0, 0, 1]], t = [];
    for (var i = 1; i < nlat; i++) {
      var th = Math.PI * i / nlat;
      for (var k = 0; k < nlon; k++) {
        var ph = 2 * Math.PI * k / nlon;
        v.push([Math.sin(th) * Math.cos(ph), Math.sin(th) * Math.sin(ph), Math.cos(th)]);
      }
    }
    v.push([0, 0, -1]);
    var south = v.length - 1;
    function at(i, k) { return 1 + (i - 1) * nlon + (k % nlon); }
    for (var k2 = 0; k2 < nlon; k2++) {
      t.push([0, at(1, k2), at(1, k2 + 1)]);
      for (var i2 = 1; i2 < nlat - 1; i2++) {
        t.push([at(i2, k2), at(i2 + 1, k2), at(i2 + 1, k2 + 1)]);
        t.push([at(i2, k2), at(i2 + 1, k2 + 1), at(i2, k2 + 1)]);
      }
      t.push([south, at(nlat - 1, k2 + 1), at(nlat - 1, k2)]);
    }
    return { v: v, t: t };
  }

  function ellipsoidMesh(e, unit) {
    var smax = Math.max(e.semi_axes[0], e.semi_axes[1], e.semi_axes[2]);
    // A zero semi-axis (a slender rod's) is drawn thin, not invisible.
    var s = e.semi_axes.map(function (x) { return Math.max(x, 0.02 * smax); });
    var v = unit.v.map(function (u) {
      var p = e.center.slice();
      for (var k = 0; k < 3; k++) {
        for (var c = 0; c < 3; c++) p[c] += e.axes[k][c] * s[k] * u[k];
      }
      return p;
    });
    return { v: v, t: unit.t };
  }

  function GlideViewer(root, data) {
    var self = this;
    this.data = data;
    this.frame = 0;
    this.time = data.time.length ? data.time[0] : 0;
    this.playing = false;
    this.speed = 1;
    this.view = 'hull';
    this.drawn = 0;
    var nm = data.bodies.filter(function (b) { return b.moving; }).length;
    this.nMoving = nm;
    var unit = sphere(10, 18);
    this.meshes = data.bodies.map(function (b) {
      return {
        hull: { v: b.hull_vertices, t: b.hull_triangles },
        ellipsoid: b.ellipsoid ? ellipsoidMesh(b.ellipsoid, unit) : { v: b.hull_vertices, t: b.hull_triangles }
      };
    });

    root.classList.add('glide-viewer');
    root.innerHTML =
      '<div class="gv-bar">' +
      '<button class="gv-play" type="button">Play</button>' +
      '<input class="gv-time" type="range" min="0" step="1" value="0" aria-label="time">' +
      '<label>speed <select class="gv-speed">' +
      '<option value="0.1">0.1×</option><option value="0.25">0.25×</option><option value="0.5">0.5×</option>' +
      '<option value="1" selected>1×</option><option value="2">2×</option><option value="4">4×</option>' +
      '</select></label>' +
      '<label>bodies <select class="gv-view"><option value="hull">convex hulls</option>' +
      '<option value="ellipsoid">inertia ellipsoids</option></select></label>' +
      '<span class="gv-readout"></span>' +
      '</div><canvas class="gv-canvas" width="960" height="600"></canvas>';
    this.canvas = root.querySelector('.gv-canvas');
    this.slider = root.querySelector('.gv-time');
    this.readout = root.querySelector('.gv-readout');
    this.playButton = root.querySelector('.gv-play');
    this.slider.max = String(Math.max(0, data.time.length - 1));
    if (data.time.length <= 1) {
      // One pose (e.g. the control page's jog view): nothing to play.
      this.playButton.style.display = 'none';
      this.slider.style.display = 'none';
      root.querySelector('.gv-speed').parentNode.style.display = 'none';
    }

    this.playButton.addEventListener('click', function () { self.setPlaying(!self.playing); });
    this.slider.addEventListener('input', function () { self.setFrame(parseInt(self.slider.value, 10)); });
    root.querySelector('.gv-speed').addEventListener('change', function (e) { self.speed = parseFloat(e.target.value); });
    root.querySelector('.gv-view').addEventListener('change', function (e) { self.setView(e.target.value); });

    this.fitCamera();
    this.installMouse();
    this.draw();
    window.glideViewer = this;
  }

  GlideViewer.prototype.bodyPose = function (b, f) {
    var p = this.data.poses[f];
    var o = 7 * b;
    return { p: [p[o], p[o + 1], p[o + 2]], q: [p[o + 3], p[o + 4], p[o + 5], p[o + 6]] };
  };

  GlideViewer.prototype.fitCamera = function () {
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    var self = this;
    var frames = this.data.time.length ? [0, Math.floor(this.data.time.length / 2), this.data.time.length - 1] : [];
    frames.forEach(function (f) {
      self.data.bodies.forEach(function (b, i) {
        var pose = b.moving ? self.bodyPose(i, f) : { p: [0, 0, 0], q: [1, 0, 0, 0] };
        b.hull_vertices.forEach(function (v) {
          var w = rotate(pose.q, v);
          for (var c = 0; c < 3; c++) {
            var x = w[c] + pose.p[c];
            lo[c] = Math.min(lo[c], x); hi[c] = Math.max(hi[c], x);
          }
        });
      });
    });
    if (!isFinite(lo[0])) { lo = [-1, -1, -1]; hi = [1, 1, 1]; }
    this.lo = lo; this.hi = hi;
    this.target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    var ext = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
    this.extent = ext;
    this.dist = 2.6 * ext;
    this.az = -0.9;
    this.el = 0.45;
  };

  GlideViewer.prototype.installMouse = function () {
    var self = this, c = this.canvas, drag = null;
    c.addEventListener('contextmenu', function (e) { e.preventDefault(); });
    c.addEventListener('pointerdown', function (e) {
      drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
      if (c.setPointerCapture) c.setPointerCapture(e.pointerId);
    });
    c.addEventListener('pointermove', function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) self.pan(dx, dy); else self.orbit(dx, dy);
    });
    c.addEventListener('pointerup', function () { drag = null; });
    c.addEventListener('wheel', function (e) {
      e.preventDefault();
      self.zoom(Math.exp(e.deltaY * 0.001));
    }, { passive: false });
  };

  GlideViewer.prototype.orbit = function (dx, dy) {
    this.az -= dx * 0.01;
    this.el = Math.max(-1.5, Math.min(1.5, this.el + dy * 0.01));
    this.draw();
  };
  GlideViewer.prototype.zoom = function (factor) {
    this.dist = Math.max(0.05 * this.extent, Math.min(50 * this.extent, this.dist * factor));
    this.draw();
  };
  GlideViewer.prototype.pan = function (dx, dy) {
    var cam = this.camera();
    var s = this.dist / cam.focal;
    for (var c = 0; c < 3; c++) this.target[c] += (-dx * cam.r[c] + dy * cam.u[c]) * s;
    this.draw();
  };

  GlideViewer.prototype.camera = function () {
    var ce = Math.cos(this.el);
    var eye = [
      this.target[0] + this.dist * ce * Math.cos(this.az),
      this.target[1] + this.dist * ce * Math.sin(this.az),
      this.target[2] + this.dist * Math.sin(this.el)
    ];
    var f = norm(sub(this.target, eye));
    var r = norm(cross(f, [0, 0, 1]));
    var u = cross(r, f);
    var h = this.canvas.height;
    return { eye: eye, f: f, r: r, u: u, focal: 0.5 * h / Math.tan(0.5 * 0.7), cx: this.canvas.width / 2, cy: h / 2 };
  };

  GlideViewer.prototype.setPlaying = function (on) {
    var self = this;
    if (on && this.frame >= this.data.time.length - 1) this.setFrame(0);
    this.playing = on;
    this.playButton.textContent = on ? 'Pause' : 'Play';
    if (!on) return;
    var last = null;
    function tick(now) {
      if (!self.playing) return;
      if (last !== null) {
        var t = self.time + (now - last) / 1000 * self.speed;
        var tEnd = self.data.time[self.data.time.length - 1];
        if (t >= tEnd) { t = tEnd; self.playing = false; self.playButton.textContent = 'Play'; }
        self.setTime(t);
      }
      last = now;
      if (self.playing) requestAnimationFrame(tick);
    }
    requestAnimationFrame(tick);
  };

  GlideViewer.prototype.setTime = function (t) {
    var ts = this.data.time, lo = 0, hi = ts.length - 1;
    if (hi < 0) return;
    while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid - 1; }
    this.frame = lo;
    this.time = t;
    this.slider.value = String(lo);
    this.draw();
  };

  GlideViewer.prototype.setFrame = function (f) {
    f = Math.max(0, Math.min(this.data.time.length - 1, f | 0));
    this.frame = f;
    this.time = this.data.time[f];
    this.slider.value = String(f);
    this.draw();
  };

  GlideViewer.prototype.setView = function (v) {
    this.view = v === 'ellipsoid' ? 'ellipsoid' : 'hull';
    this.draw();
  };

  // World positions of the moving bodies' origins at the current frame (for tests and readouts).
  GlideViewer.prototype.state = function () {
    var self = this, out = [];
    this.data.bodies.forEach(function (b, i) {
      if (b.moving) out.push({ name: b.name, position: self.bodyPose(i, self.frame).p });
    });
    return { time: this.time, frame: this.frame, playing: this.playing, view: this.view, bodies: out,
      error: this.data.error ? this.data.error[this.frame] : null, triangles: this.drawn };
  };

  GlideViewer.prototype.draw = function () {
    var ctx = this.canvas.getContext('2d');
    var W = this.canvas.width, H = this.canvas.height;
    var cam = this.camera();
    var self = this;
    function project(p) {
      var d = sub(p, cam.eye);
      var z = dot(d, cam.f);
      return [cam.cx + cam.focal * dot(d, cam.r) / z, cam.cy - cam.focal * dot(d, cam.u) / z, z];
    }
    ctx.fillStyle = '#f7f7f4';
    ctx.fillRect(0, 0, W, H);

    // Ground grid under the mechanism.
    var z0 = this.lo[2], step = Math.pow(10, Math.floor(Math.log10(this.extent))) / 2;
    var gx0 = Math.floor((this.lo[0] - this.extent * 0.3) / step) * step;
    var gy0 = Math.floor((this.lo[1] - this.extent * 0.3) / step) * step;
    var gx1 = this.hi[0] + this.extent * 0.3, gy1 = this.hi[1] + this.extent * 0.3;
    ctx.strokeStyle = '#d8d8d0';
    ctx.lineWidth = 1;
    function segment(a, b) {
      var pa = project(a), pb = project(b);
      if (pa[2] <= 0 || pb[2] <= 0) return;
      ctx.beginPath(); ctx.moveTo(pa[0], pa[1]); ctx.lineTo(pb[0], pb[1]); ctx.stroke();
    }
    for (var x = gx0; x <= gx1 + 1e-9; x += step) segment([x, gy0, z0], [x, gy1, z0]);
    for (var y = gy0; y <= gy1 + 1e-9; y += step) segment([gx0, y, z0], [gx1, y, z0]);
    // World axes at the origin.
    var al = this.extent * 0.15;
    [['#c0392b', [al, 0, 0]], ['#27ae60', [0, al, 0]], ['#2c6fbb', [0, 0, al]]].forEach(function (a) {
      ctx.strokeStyle = a[0]; ctx.lineWidth = 2; segment([0, 0, 0], a[1]);
    });

    // Bodies: every visible triangle, far to near.
    var light = norm([cam.u[0] - cam.f[0] + 0.3 * cam.r[0], cam.u[1] - cam.f[1] + 0.3 * cam.r[1], cam.u[2] - cam.f[2] + 0.3 * cam.r[2]]);
    var tris = [];
    this.data.bodies.forEach(function (b, i) {
      var mesh = self.meshes[i][self.view];
      var pose = b.moving ? self.bodyPose(i, self.frame) : { p: [0, 0, 0], q: [1, 0, 0, 0] };
      var wv = mesh.v.map(function (v) {
        var w = rotate(pose.q, v);
        return [w[0] + pose.p[0], w[1] + pose.p[1], w[2] + pose.p[2]];
      });
      var pv = wv.map(project);
      mesh.t.forEach(function (t) {
        var a = wv[t[0]], bb = wv[t[1]], c = wv[t[2]];
        var n = cross(sub(bb, a), sub(c, a));
        if (dot(n, sub(cam.eye, a)) <= 0) return;
        var pa = pv[t[0]], pb = pv[t[1]], pc = pv[t[2]];
        if (pa[2] <= 0 || pb[2] <= 0 || pc[2] <= 0) return;
        var k = 0.35 + 0.65 * Math.max(0, dot(norm(n), light));
        tris.push({ z: (pa[2] + pb[2] + pc[2]) / 3, p: [pa, pb, pc], c: b.color, k: k });
      });
    });
    tris.sort(function (a, b) { return b.z - a.z; });
    tris.forEach(function (t) {
      var col = 'rgb(' + Math.round(255 * t.c[0] * t.k) + ',' + Math.round(255 * t.c[1] * t.k) + ',' + Math.round(255 * t.c[2] * t.k) + ')';
      ctx.fillStyle = col; ctx.strokeStyle = col; ctx.lineWidth = 0.6;
      ctx.beginPath();
      ctx.moveTo(t.p[0][0], t.p[0][1]); ctx.lineTo(t.p[1][0], t.p[1][1]); ctx.lineTo(t.p[2][0], t.p[2][1]);
      ctx.closePath(); ctx.fill(); ctx.stroke();
    });
    this.drawn = tris.length;

    // Paths: the reference (dashed) and the traced body's path up to now.
    function polyline(points, upto) {
      var started = false;
      ctx.beginPath();
      for (var i = 0; i <= upto && i < points.length; i++) {
        var p = project(points[i]);
        if (p[2] <= 0) continue;
        if (!started) { ctx.moveTo(p[0], p[1]); started = true; } else ctx.lineTo(p[0], p[1]);
      }
      ctx.stroke();
    }
    if (this.data.reference) {
      ctx.setLineDash([6, 4]); ctx.strokeStyle = '#555'; ctx.lineWidth = 1.5;
      polyline(this.data.reference, this.data.reference.length - 1);
      ctx.setLineDash([]);
    }
    if (this.data.trace !== null && this.data.trace !== undefined) {
      if (!this.tracePath) {
        this.tracePath = this.data.poses.map(function (_, f) { return self.bodyPose(self.data.trace, f).p; });
      }
      ctx.strokeStyle = '#0b3d91'; ctx.lineWidth = 2;
      polyline(this.tracePath, this.frame);
    }

    var txt = 't = ' + this.time.toFixed(3) + ' s';
    if (this.data.error) txt += '   tracking error = ' + (this.data.error[this.frame] * 1000).toFixed(4) + ' mm';
    this.readout.textContent = txt;
    ctx.fillStyle = '#222'; ctx.font = '15px sans-serif';
    ctx.fillText(this.data.title, 12, 22);
    ctx.fillText(txt, 12, 42);
  };

  window.GlideViewer = GlideViewer;
})();
