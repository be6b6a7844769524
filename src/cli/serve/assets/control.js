// The control page: live IK while jogging, and runs of the controller diagrams through `glide run`.
(function () {
  'use strict';
  var $ = function (id) { return document.getElementById(id); };
  var robot = null, diagrams = [], ikSeq = 0;
  window.glideControl = { ikDone: 0, runDone: 0, lastRun: null };

  function fmt(x, n) { return (typeof x === 'number') ? x.toFixed(n) : String(x); }

  function showIk(r) {
    var err = $('ik-error');
    if (!r.ok) {
      err.textContent = 'unreachable: ' + r.error;
      err.classList.remove('hidden');
      ['d1', 'd2', 'd3', 't11', 't21', 't31', 't12', 't22', 't32', 'm1', 'm2', 'm3'].forEach(function (k) { $('ik-' + k).textContent = '—'; });
      return;
    }
    err.classList.add('hidden');
    err.textContent = '';
    var p = r.pose;
    for (var i = 0; i < 3; i++) {
      $('ik-d' + (i + 1)).textContent = fmt(p.d[i], 6);
      $('ik-t' + (i + 1) + '1').textContent = fmt(p.theta[i][0], 6);
      $('ik-t' + (i + 1) + '2').textContent = fmt(p.theta[i][1], 6);
      $('ik-m' + (i + 1)).textContent = fmt(p.margin[i], 6);
    }
  }

  function jog() {
    var seq = ++ikSeq;
    var q = 'x=' + encodeURIComponent($('jog-x').value) + '&y=' + encodeURIComponent($('jog-y').value) + '&z=' + encodeURIComponent($('jog-z').value);
    fetch('/api/ik?' + q).then(function (r) { return r.json(); }).then(function (r) {
      if (seq !== ikSeq) return;
      showIk(r);
      if (!r.ok) { window.glideControl.ikDone++; return; }
      // The robot drawn at the jogged pose: the multibody model assembled there.
      return fetch('/api/pose?' + q).then(function (x) { return x.json(); }).then(function (v) {
        if (seq !== ikSeq) return;
        if (v.ok) {
          if (!window.jogViewer) {
            window.jogViewer = new GlideViewer($('jog-viewer'), v.view);
            window.glideViewer = null;
          } else {
            window.jogViewer.data.poses = v.view.poses;
            window.jogViewer.tracePath = null;
            window.jogViewer.draw();
          }
        }
        window.glideControl.ikDone++;
      });
    });
  }

  function bindAxis(k, i) {
    var num = $('jog-' + k), rng = $('jog-' + k + '-range');
    var lo = robot.home[i] - robot.stroke[i], hi = robot.home[i] + robot.stroke[i];
    rng.min = String(lo - 0.2); rng.max = String(hi + 0.2);
    num.value = String(robot.home[i]); rng.value = String(robot.home[i]);
    num.addEventListener('input', function () { rng.value = num.value; jog(); });
    rng.addEventListener('input', function () { num.value = rng.value; jog(); });
  }

  function showParams() {
    var d = diagrams[$('diagram').selectedIndex];
    var box = $('params');
    box.innerHTML = '';
    if (!d) return;
    d.params.forEach(function (p) {
      if (p.key.indexOf(d.trajectory + '.') === 0) return;
      var row = document.createElement('div');
      row.className = 'row';
      var id = 'param-' + p.key.replace(/\./g, '-');
      row.innerHTML = '<label for="' + id + '">' + p.key + '</label><input type="number" id="' + id + '" data-key="' + p.key + '" value="' + p.value + '">';
      box.appendChild(row);
    });
    if (d.stop_time) $('stop-time').value = String(d.stop_time);
  }

  function showTrajectory() {
    var k = $('trajectory').value;
    ['circle', 'line', 'waypoints'].forEach(function (n) { $('traj-' + n).classList.toggle('hidden', n !== k); });
  }

  function vals(ids) { return ids.map(function (id) { return parseFloat($(id).value); }); }

  function trajectory() {
    var k = $('trajectory').value;
    if (k === 'circle') return { kind: 'circle', center: vals(['c-x', 'c-y', 'c-z']), radius: parseFloat($('c-r').value), period: parseFloat($('c-T').value) };
    if (k === 'line') return { kind: 'line', from: vals(['l-x0', 'l-y0', 'l-z0']), to: vals(['l-x1', 'l-y1', 'l-z1']), duration: parseFloat($('l-T').value) };
    var pts = $('w-pts').value.trim().split(/\n+/).map(function (l) { return l.trim().split(/[\s,]+/).map(parseFloat); });
    return { kind: 'waypoints', points: pts, segment: parseFloat($('w-dt').value) };
  }

  function runIt() {
    var d = diagrams[$('diagram').selectedIndex];
    if (!d) return;
    var params = {};
    Array.prototype.forEach.call(document.querySelectorAll('#params input'), function (inp) { params[inp.dataset.key] = parseFloat(inp.value); });
    var body = { diagram: d.file, trajectory: trajectory(), params: params, stop_time: parseFloat($('stop-time').value) };
    $('run-status').textContent = 'running…';
    $('run-button').disabled = true;
    $('run-error').classList.add('hidden');
    fetch('/api/run', { method: 'POST', headers: { 'Content-Type': 'application/json', 'X-Glide-Token': document.querySelector('meta[name=glide-token]').content }, body: JSON.stringify(body) })
      .then(function (r) { return r.json(); })
      .then(function (r) {
        window.glideControl.lastRun = r;
        $('run-button').disabled = false;
        $('run-command').querySelector('code').textContent = r.command || '';
        if (!r.ok) {
          $('run-status').textContent = 'failed' + (r.exit_code !== undefined ? ' (exit code ' + r.exit_code + ')' : '');
          $('run-error').textContent = r.errors;
          $('run-error').classList.remove('hidden');
        } else {
          $('run-status').textContent = 'done';
          $('run-status').className = 'ok';
        }
        var t = $('run-metrics');
        t.innerHTML = '';
        if (r.metrics) {
          Object.keys(r.metrics).forEach(function (k) {
            var v = r.metrics[k];
            var tr = document.createElement('tr');
            tr.innerHTML = '<th>' + k + '</th><td>' + (Array.isArray(v) ? v.map(function (x) { return fmt(x, 4); }).join(', ') : (typeof v === 'number' ? v.toPrecision(5) : String(v))) + '</td>';
            t.appendChild(tr);
          });
        }
        var plots = $('plots');
        plots.innerHTML = '';
        (r.plots || []).forEach(function (src) {
          var img = document.createElement('img');
          img.src = src + '?t=' + Date.now();
          img.alt = src.split('/').pop();
          img.className = 'plot';
          plots.appendChild(img);
        });
        var v = $('run-viewer');
        v.innerHTML = '';
        if (r.animation) new GlideViewer(v, r.animation);
        window.glideControl.runDone++;
      })
      .catch(function (e) {
        $('run-button').disabled = false;
        $('run-status').textContent = 'failed: ' + e;
      });
  }

  Promise.all([fetch('/api/robot').then(function (r) { return r.json(); }), fetch('/api/diagrams').then(function (r) { return r.json(); })])
    .then(function (res) {
      robot = res[0];
      diagrams = res[1];
      $('robot-info').textContent = 'robot: ' + robot.name + ', home (' + robot.home.join(', ') + ') m, strokes ±(' + robot.stroke.join(', ') + ') m';
      ['x', 'y', 'z'].forEach(bindAxis);
      var sel = $('diagram');
      diagrams.forEach(function (d) { var o = document.createElement('option'); o.value = d.file; o.textContent = d.file; sel.appendChild(o); });
      sel.addEventListener('change', showParams);
      $('trajectory').addEventListener('change', showTrajectory);
      $('run-button').addEventListener('click', runIt);
      showParams();
      showTrajectory();
      jog();
      window.glideControl.ready = true;
    });
})();
