/* delta-haptics viewer: the Delta drawn from its kinematics (a port of
 * crates/delta-core geometry.rs and kinematics.rs), the virtual scene, the
 * user's and the rendered force as arrows, scrolling plots and the state
 * machine. Plain JavaScript and a 2D canvas: no library, no network.
 *
 * Used by the live page of `host-sim view` (live.js feeds it from the
 * WebSocket) and by every run's self-contained index.html (fed with the
 * embedded frames). What it drew last is in window.deltaView.drawn, for
 * people and for the browser tests.
 */
(function (global) {
  'use strict';

  var SQRT3 = Math.sqrt(3);
  var AXIS_COLOURS = ['#005ac8', '#c82828', '#14963c'];

  // ---- vectors -----------------------------------------------------------
  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function mul(a, k) { return [a[0] * k, a[1] * k, a[2] * k]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) {
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  }
  function norm(a) { return Math.sqrt(dot(a, a)); }
  function unit(a) { var n = norm(a); return n > 0 ? mul(a, 1 / n) : [0, 0, 0]; }

  // ---- kinematics (delta-core) -------------------------------------------
  /** cos α_i, sin α_i of leg i, α = 0°, 120°, 240° (Table 1). */
  function legRotation(i) {
    if (i === 0) return [1, 0];
    if (i === 1) return [-0.5, SQRT3 / 2];
    return [-0.5, -SQRT3 / 2];
  }
  /** Leg frame → base frame (rotation by +α_i about Z). */
  function fromLeg(i, v) {
    var r = legRotation(i);
    return [r[0] * v[0] - r[1] * v[1], r[1] * v[0] + r[0] * v[1], v[2]];
  }
  function baseInradius(g) { return g.base_side_m * SQRT3 / 6; }
  function platformInradius(g) { return g.platform_side_m * SQRT3 / 6; }
  /** O_i1: the actuated joint of leg i (midpoint of a base side), m. */
  function baseJoint(g, i) { return fromLeg(i, [0, -baseInradius(g), 0]); }
  /** O_i2: the elbow, end of the lower arm at angle θ (3.4.8), m. */
  function elbow(g, i, th) {
    var a1 = g.lower_arm_m;
    return fromLeg(i, [0, -baseInradius(g) - a1 * Math.sin(th), a1 * Math.cos(th)]);
  }
  /** P_i − x: platform centre to the rods' attachment of leg i, m. */
  function platformOffset(g, i) { return fromLeg(i, [0, -platformInradius(g), 0]); }
  function sphereCentre(g, i, th) { return sub(elbow(g, i, th), platformOffset(g, i)); }

  function solve3(m, r) {
    var d = function (a) {
      return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
        a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
        a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    };
    var det = d(m);
    if (!(Math.abs(det) > 1e-30)) return null;
    var out = [0, 0, 0];
    for (var c = 0; c < 3; c++) {
      var mc = m.map(function (row, k) { var x = row.slice(); x[c] = r[k]; return x; });
      out[c] = d(mc) / det;
    }
    return out;
  }

  /** Newton steps on |x − c_i|² = a_2² (as refine_fk). */
  function refine(g, c, x0, steps) {
    var a2sq = g.rod_m * g.rod_m;
    var x = x0;
    for (var s = 0; s < steps; s++) {
      var jx = [], r = [];
      for (var i = 0; i < 3; i++) {
        var u = sub(x, c[i]);
        r.push(dot(u, u) - a2sq);
        jx.push(mul(u, 2));
      }
      var dx = solve3(jx, r);
      if (!dx || !dx.every(isFinite)) break;
      x = sub(x, dx);
    }
    return x;
  }

  /** Forward kinematics (3.5.1)-(3.5.24): the platform centre for the actuated
   *  angles θ, on the device's assembly mode (det J_x > 0), m. */
  function forwardKinematics(g, theta) {
    var c = [0, 1, 2].map(function (i) { return sphereCentre(g, i, theta[i]); });
    var a2sq = g.rod_m * g.rod_m;
    var k = c.map(function (ci) { return [-2 * ci[0], -2 * ci[1], -2 * ci[2], dot(ci, ci) - a2sq]; });
    var m11 = k[0][0] - k[2][0], m12 = k[0][1] - k[2][1], m13 = k[0][2] - k[2][2], m14 = k[0][3] - k[2][3];
    var m21 = k[1][0] - k[2][0], m22 = k[1][1] - k[2][1], m23 = k[1][2] - k[2][2], m24 = k[1][3] - k[2][3];
    var det = m11 * m22 - m12 * m21;
    var scale = (Math.abs(m11) + Math.abs(m12)) * (Math.abs(m21) + Math.abs(m22));
    if (!(Math.abs(det) > 1e-9 * scale)) {
      return refine(g, c, [0, 0, Math.max(g.lower_arm_m, g.rod_m)], 30);
    }
    var c11 = (-m13 * m22 + m23 * m12) / det;
    var c12 = (-m14 * m22 + m24 * m12) / det;
    var c21 = (-m23 * m11 + m13 * m21) / det;
    var c22 = (-m24 * m11 + m14 * m21) / det;
    var qa = c11 * c11 + c21 * c21 + 1;
    var qb = 2 * c12 * c11 + 2 * c22 * c21 + k[0][0] * c11 + k[0][1] * c21 + k[0][2];
    var qc = c12 * c12 + c22 * c22 + k[0][0] * c12 + k[0][1] * c22 + k[0][3];
    var disc = qb * qb - 4 * qa * qc;
    if (!(disc >= 0)) return null;
    var sq = Math.sqrt(disc);
    var q = qb >= 0 ? -(qb + sq) / 2 : (sq - qb) / 2;
    var z1 = q / qa, z2 = q !== 0 ? qc / q : z1;
    var sol = function (z) { return refine(g, c, [c11 * z + c12, c21 * z + c22, z], 2); };
    var r1 = sol(z1), r2 = sol(z2);
    var n = cross(sub(c[1], c[0]), sub(c[2], c[0]));
    return dot(sub(r1, c[0]), n) >= dot(sub(r2, c[0]), n) ? r1 : r2;
  }

  /** Passive rod angles (θ_i2, θ_i3) of leg i (3.4.28)-(3.4.38): the rod
   *  u = R_{i2}^O (P_i − O_i2) = a_2 (sin θ3, −sin θ2 cos θ3, cos θ2 cos θ3). */
  function passiveAngles(g, x, theta, i) {
    var ub = sub(add(x, platformOffset(g, i)), elbow(g, i, theta[i]));
    var r = legRotation(i);
    var l = [r[0] * ub[0] + r[1] * ub[1], -r[1] * ub[0] + r[0] * ub[1], ub[2]];
    var s = Math.sin(theta[i]), co = Math.cos(theta[i]);
    var a = l[0], b = co * l[1] + s * l[2], cc = -s * l[1] + co * l[2];
    return [Math.atan2(-b, cc), Math.atan2(a, Math.sqrt(b * b + cc * cc))];
  }

  /** The rod vector of leg i from its own angles (θ_i1, θ_i2, θ_i3) (3.4.30),
   *  base frame, m: O_i5 − O_i2. */
  function rodVector(g, i, th1, th2, th3) {
    var v = [Math.sin(th3), -Math.sin(th2) * Math.cos(th3), Math.cos(th2) * Math.cos(th3)];
    v = mul(v, g.rod_m);
    var s = Math.sin(th1), c = Math.cos(th1);
    return fromLeg(i, [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]]);
  }

  /** Everything drawn for actuated angles θ: base joints, elbows, the two
   *  rods of each leg (from FK and the passive angles), the platform. */
  function pose(g, theta) {
    var x = forwardKinematics(g, theta);
    if (!x || !x.every(isFinite)) return null;
    var legs = [], closure = 0;
    for (var i = 0; i < 3; i++) {
      var e = elbow(g, i, theta[i]);
      var pa = passiveAngles(g, x, theta, i);
      var rod = rodVector(g, i, theta[i], pa[0], pa[1]);
      var attach = add(x, platformOffset(g, i));
      closure = Math.max(closure, norm(sub(add(e, rod), attach)));
      var axis = mul(fromLeg(i, [1, 0, 0]), g.rod_spacing_m / 2);
      legs.push({
        joint: baseJoint(g, i), elbow: e, passive: pa,
        rods: [[add(e, axis), add(add(e, axis), rod)], [sub(e, axis), sub(add(e, rod), axis)]],
        axis: axis
      });
    }
    var rp = platformInradius(g);
    var tri = [0, 1, 2].map(function (i) { return add(x, fromLeg(i, [0, 2 * rp, 0])); });
    return { platform: x, legs: legs, closure_m: closure, platformTri: tri };
  }

  // ---- camera --------------------------------------------------------------
  function Camera() { this.reset(); }
  Camera.prototype.reset = function () {
    this.yaw = -2.2; this.pitch = 0.32; this.dist = 0.40; this.target = [0, 0, 0.075];
  };
  Camera.prototype.frame = function (w, h) {
    var cp = Math.cos(this.pitch);
    var eye = add(this.target, mul([cp * Math.cos(this.yaw), cp * Math.sin(this.yaw), Math.sin(this.pitch)], this.dist));
    var f = unit(sub(this.target, eye));
    var r = unit(cross(f, [0, 0, 1]));
    var u = cross(r, f);
    var focal = 1.25 * Math.min(w, h);
    return function (p) {
      var v = sub(p, eye);
      var zc = Math.max(dot(v, f), 1e-4);
      return [w / 2 + focal * dot(v, r) / zc, h / 2 - focal * dot(v, u) / zc, zc];
    };
  };

  // ---- plots ---------------------------------------------------------------
  function plotRows(setup) {
    var w = (setup && setup.walls) || {};
    var v = (setup && setup.supply_v) || 12;
    var axis = ['x', 'y', 'z'], ax = ['X', 'Y', 'Z'];
    return {
      position: axis.map(function (a, k) {
        var lines = [];
        if (k === 1 && isFinite(w.vertical_y_m)) lines.push(w.vertical_y_m);
        if (k === 2 && isFinite(w.horizontal_z_m)) lines.push(w.horizontal_z_m);
        return {
          label: ax[k] + ' (mm)', k: 1e3, hlines: lines,
          series: [{ key: a + '_m', colour: AXIS_COLOURS[0] }, { key: a + '_ref_m', colour: AXIS_COLOURS[1], dash: [6, 4] }]
        };
      }),
      force: axis.map(function (a, k) {
        return {
          label: 'F' + a + ' (N)', k: 1, hlines: [0],
          series: [
            { key: 'f' + a + '_meas_n', colour: AXIS_COLOURS[0] },
            { key: 'f' + a + '_ref_n', colour: AXIS_COLOURS[1], dash: [6, 4] },
            { key: 'f' + a + '_user_n', colour: AXIS_COLOURS[2] }
          ]
        };
      }),
      voltage: [{
        label: 'U (V)', k: 1, hlines: [-v, v], fixed: [-v * 1.1, v * 1.1],
        series: [1, 2, 3].map(function (m) { return { key: 'u' + m + '_v', colour: AXIS_COLOURS[m - 1] }; })
      }]
    };
  }

  function lowerBound(frames, t) {
    var lo = 0, hi = frames.length;
    while (lo < hi) {
      var mid = (lo + hi) >> 1;
      if (frames[mid].t_s < t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  function drawPlot(canvas, rows, frames, t0, t1, cursor) {
    var ctx = fit(canvas);
    var w = canvas.clientWidth, h = canvas.clientHeight;
    ctx.clearRect(0, 0, w, h);
    ctx.font = '11px sans-serif';
    var left = 58, right = 8, top = 6, gap = 8;
    var rh = (h - top - 18 - gap * (rows.length - 1)) / rows.length;
    var i0 = Math.max(0, lowerBound(frames, t0) - 1), i1 = Math.min(frames.length, lowerBound(frames, t1) + 1);
    var span = Math.max(t1 - t0, 1e-6);
    var xs = function (t) { return left + (w - left - right) * (t - t0) / span; };
    rows.forEach(function (row, r) {
      var y0 = top + r * (rh + gap);
      var lo = Infinity, hi = -Infinity;
      if (row.fixed) { lo = row.fixed[0]; hi = row.fixed[1]; } else {
        for (var i = i0; i < i1; i++) {
          row.series.forEach(function (s) {
            var v = frames[i][s.key];
            if (typeof v === 'number') { v *= row.k; if (v < lo) lo = v; if (v > hi) hi = v; }
          });
        }
        row.hlines.forEach(function (v) { v *= row.k; if (v < lo) lo = v; if (v > hi) hi = v; });
        if (!isFinite(lo)) { lo = -1; hi = 1; }
        var pad = Math.max((hi - lo) * 0.08, 1e-3);
        lo -= pad; hi += pad;
      }
      var ys = function (v) { return y0 + rh - rh * (v - lo) / (hi - lo); };
      ctx.strokeStyle = '#bbb'; ctx.lineWidth = 1; ctx.setLineDash([]);
      ctx.strokeRect(left, y0, w - left - right, rh);
      ctx.fillStyle = '#333';
      ctx.fillText(row.label, 2, y0 + 11);
      ctx.fillText(hi.toFixed(hi - lo < 1 ? 3 : 1), 2, y0 + 24);
      ctx.fillText(lo.toFixed(hi - lo < 1 ? 3 : 1), 2, y0 + rh - 2);
      ctx.strokeStyle = '#000'; ctx.setLineDash([5, 4]);
      row.hlines.forEach(function (v) {
        ctx.beginPath(); ctx.moveTo(left, ys(v * row.k)); ctx.lineTo(w - right, ys(v * row.k)); ctx.stroke();
      });
      ctx.save();
      ctx.beginPath(); ctx.rect(left, y0, w - left - right, rh); ctx.clip();
      row.series.forEach(function (s) {
        ctx.strokeStyle = s.colour; ctx.lineWidth = 1.6; ctx.setLineDash(s.dash || []);
        ctx.beginPath();
        var pen = false;
        for (var i = i0; i < i1; i++) {
          var v = frames[i][s.key];
          if (typeof v !== 'number') { pen = false; continue; }
          var px = xs(frames[i].t_s), py = ys(v * row.k);
          if (pen) ctx.lineTo(px, py); else ctx.moveTo(px, py);
          pen = true;
        }
        ctx.stroke();
      });
      ctx.restore();
    });
    ctx.setLineDash([]);
    ctx.fillStyle = '#333';
    ctx.fillText(t0.toFixed(2) + ' s', left, h - 4);
    var end = t1.toFixed(2) + ' s';
    ctx.fillText(end, w - right - ctx.measureText(end).width, h - 4);
    if (cursor !== undefined && cursor >= t0 && cursor <= t1) {
      ctx.strokeStyle = '#888'; ctx.beginPath(); ctx.moveTo(xs(cursor), top); ctx.lineTo(xs(cursor), h - 16); ctx.stroke();
    }
  }

  function fit(canvas) {
    var dpr = global.devicePixelRatio || 1;
    var w = Math.max(10, canvas.clientWidth), h = Math.max(10, canvas.clientHeight);
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    var ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return ctx;
  }

  // ---- the viewer ----------------------------------------------------------
  function el(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    return e;
  }

  function theta(f) { return [f.theta1_rad, f.theta2_rad, f.theta3_rad]; }

  function create(root, options) {
    var opts = options || {};
    var api = global.deltaView = global.deltaView || {};
    api.stats = {
      frames_received: 0, frames_drawn: 0, first_t_s: null, last_t_s: null, received_t_s: [],
      run: 0, run_ended: false, recorded_frames: 0, fps: 0, errors: api.errors || []
    };
    api.drawn = null;
    api.drawnLog = [];

    root.classList.add('delta-view');
    var head = el('div', 'dv-head');
    var title = el('span', 'dv-title', opts.title || 'delta-haptics');
    var conn = el('span', 'dv-badge dv-conn', opts.mode === 'live' ? 'connecting' : 'recorded');
    var stateBadge = el('span', 'dv-badge dv-state', 'no data');
    var faults = el('span', 'dv-faults', '');
    head.append(title, conn, stateBadge, faults);
    var body = el('div', 'dv-body');
    var sceneBox = el('div', 'dv-scene');
    var scene = el('canvas', 'dv-scene-canvas');
    scene.setAttribute('data-role', 'scene');
    var legend = el('div', 'dv-legend');
    sceneBox.append(scene, legend);
    var side = el('div', 'dv-side');
    var controls = el('div', 'dv-controls');
    var replay = el('div', 'dv-replay');
    replay.hidden = true;
    var play = el('button', 'dv-play', '▶ play');
    var slider = el('input', 'dv-slider');
    slider.type = 'range'; slider.min = 0; slider.max = 1000; slider.value = 0; slider.step = 1;
    var speed = el('select', 'dv-speed');
    [['0.1', '0.1×'], ['0.25', '0.25×'], ['1', '1×']].forEach(function (o) {
      var op = el('option', '', o[1]); op.value = o[0]; speed.append(op);
    });
    speed.value = '0.25';
    var clock = el('span', 'dv-clock', 't = 0.000 s');
    replay.append(play, slider, speed, clock);
    var readout = el('pre', 'dv-readout', '');
    var notice = el('div', 'dv-notice', '');
    side.append(controls, replay, readout, notice);
    sceneBox.append(side);
    var plots = el('div', 'dv-plots');
    var canvases = {};
    [['position', 'Position vs reference (— true, - - reference, · · wall)'],
      ['force', 'Force: — measured by the sensor, - - reference, — user'],
      ['voltage', 'Motor voltages U1 U2 U3 with the ±supply limits']].forEach(function (p) {
      var box = el('figure', 'dv-plot dv-plot-' + p[0]);
      var c = el('canvas');
      box.append(el('figcaption', '', p[1]), c);
      plots.append(box);
      canvases[p[0]] = c;
    });
    body.append(sceneBox, plots);
    root.append(head, body);

    var setup = null, rows = plotRows(null);
    var frames = [];
    var mode = opts.mode || 'live';
    var cursor = null;            // frame being shown
    var playing = false, playT = 0, lastNow = null;
    var dirty = true;
    var cam = new Camera();
    var drawTimes = [];
    // Wall-clock draw rate while a live run streams (a measurement for
    // people; the tests count frames, not milliseconds).
    var live = { first: null, last: null, draws: 0 };

    // camera interaction
    var drag = null;
    scene.addEventListener('pointerdown', function (e) { drag = [e.clientX, e.clientY]; scene.setPointerCapture(e.pointerId); });
    scene.addEventListener('pointermove', function (e) {
      if (!drag) return;
      cam.yaw -= (e.clientX - drag[0]) * 0.01;
      cam.pitch = Math.max(-1.4, Math.min(1.4, cam.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY]; dirty = true;
    });
    scene.addEventListener('pointerup', function () { drag = null; });
    scene.addEventListener('wheel', function (e) {
      e.preventDefault();
      cam.dist = Math.max(0.12, Math.min(1.5, cam.dist * Math.exp(e.deltaY * 0.001))); dirty = true;
    }, { passive: false });
    scene.addEventListener('dblclick', function () { cam.reset(); dirty = true; });
    global.addEventListener('resize', function () { dirty = true; });

    function arrow(ctx, P, from, vec, colour, label, dashed) {
      var n = norm(vec);
      if (!(n > 1e-4)) return;
      var scaleM = 0.05; // m per N
      var len = Math.min(n * scaleM, 0.08);
      var tip = add(from, mul(vec, len / n));
      var a = P(from), b = P(tip);
      ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 3;
      ctx.setLineDash(dashed ? [6, 4] : []);
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
      ctx.setLineDash([]);
      var ang = Math.atan2(b[1] - a[1], b[0] - a[0]);
      ctx.beginPath();
      ctx.moveTo(b[0], b[1]);
      ctx.lineTo(b[0] - 11 * Math.cos(ang - 0.4), b[1] - 11 * Math.sin(ang - 0.4));
      ctx.lineTo(b[0] - 11 * Math.cos(ang + 0.4), b[1] - 11 * Math.sin(ang + 0.4));
      ctx.closePath(); ctx.fill();
      ctx.font = '12px sans-serif';
      ctx.fillText(label + ' ' + n.toFixed(2) + ' N' + (n * scaleM > 0.08 ? ' (clipped)' : ''), b[0] + 6, b[1] - 6);
    }

    function poly(ctx, P, pts, fill, stroke, width) {
      ctx.beginPath();
      pts.forEach(function (p, i) { var q = P(p); if (i) ctx.lineTo(q[0], q[1]); else ctx.moveTo(q[0], q[1]); });
      ctx.closePath();
      if (fill) { ctx.fillStyle = fill; ctx.fill(); }
      if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = width || 1; ctx.stroke(); }
    }

    function line(ctx, P, a, b, colour, width) {
      var p = P(a), q = P(b);
      ctx.strokeStyle = colour; ctx.lineWidth = width || 1;
      ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
    }

    function drawScene(f) {
      var ctx = fit(scene);
      var w = scene.clientWidth, h = scene.clientHeight;
      ctx.clearRect(0, 0, w, h);
      if (!setup) return null;
      var g = setup.geometry;
      var P = cam.frame(w, h);
      var x = f ? [f.x_m, f.y_m, f.z_m] : null;
      // floor grid under the base
      for (var k = -4; k <= 4; k++) {
        line(ctx, P, [k * 0.025, -0.1, 0], [k * 0.025, 0.1, 0], '#e4e4e4');
        line(ctx, P, [-0.1, k * 0.025, 0], [0.1, k * 0.025, 0], '#e4e4e4');
      }
      line(ctx, P, [0, 0, 0], [0.03, 0, 0], AXIS_COLOURS[0], 2);
      line(ctx, P, [0, 0, 0], [0, 0.03, 0], AXIS_COLOURS[1], 2);
      line(ctx, P, [0, 0, 0], [0, 0, 0.03], AXIS_COLOURS[2], 2);
      // workspace boundary
      var ws = setup.workspace || { z_m: [], rings_m: [] };
      ctx.setLineDash([]);
      ws.rings_m.forEach(function (ring, r) {
        var z = ws.z_m[r];
        poly(ctx, P, ring.map(function (p) { return [p[0], p[1], z]; }), null, 'rgba(120,120,160,0.35)', 1);
      });
      if (ws.rings_m.length > 1) {
        var nr = ws.rings_m[0].length;
        for (var m = 0; m < nr; m += Math.max(1, Math.floor(nr / 12))) {
          for (var r = 1; r < ws.rings_m.length; r++) {
            var a = ws.rings_m[r - 1][m], b = ws.rings_m[r][m];
            line(ctx, P, [a[0], a[1], ws.z_m[r - 1]], [b[0], b[1], ws.z_m[r]], 'rgba(120,120,160,0.25)');
          }
        }
      }
      // walls (translucent; red while in contact)
      var W = setup.walls || {}, e = 0.06;
      if (isFinite(W.horizontal_z_m)) {
        var zc = x && x[2] <= W.horizontal_z_m;
        var hz = W.horizontal_z_m;
        poly(ctx, P, [[-e, -e, hz], [e, -e, hz], [e, e, hz], [-e, e, hz]],
          zc ? 'rgba(220,60,40,0.28)' : 'rgba(90,140,220,0.18)', zc ? '#c33' : '#58c', 1.5);
      }
      if (isFinite(W.vertical_y_m)) {
        var yc = x && x[1] >= W.vertical_y_m;
        var vy = W.vertical_y_m, z0 = (W.horizontal_z_m || 0.05) - 0.03, z1 = z0 + 0.09;
        poly(ctx, P, [[-e, vy, z0], [e, vy, z0], [e, vy, z1], [-e, vy, z1]],
          yc ? 'rgba(220,60,40,0.28)' : 'rgba(90,140,220,0.18)', yc ? '#c33' : '#58c', 1.5);
      }
      (setup.spheres || []).forEach(function (s) {
        for (var q = 0; q < 3; q++) {
          var ring = [];
          for (var j = 0; j < 36; j++) {
            var ph = j * Math.PI / 18, u = [Math.cos(ph), Math.sin(ph)];
            var d = q === 0 ? [u[0], u[1], 0] : q === 1 ? [u[0], 0, u[1]] : [0, u[0], u[1]];
            ring.push(add(s.centre_m, mul(d, s.radius_m)));
          }
          poly(ctx, P, ring, null, 'rgba(90,140,220,0.5)', 1);
        }
      });
      // base
      var th = f ? theta(f) : null;
      var p = th && th.every(isFinite) ? pose(g, th) : null;
      var base = [0, 1, 2].map(function (i) { return fromLeg(i, [0, 2 * baseInradius(g), 0]); });
      poly(ctx, P, base, 'rgba(60,60,60,0.18)', '#333', 2);
      if (!p) return null;
      // trace of the platform (last second)
      if (f && frames.length) {
        var i1 = lowerBound(frames, f.t_s + 1e-12), i0 = lowerBound(frames, f.t_s - 1.0);
        ctx.strokeStyle = 'rgba(200,120,0,0.6)'; ctx.lineWidth = 1.2; ctx.beginPath();
        for (var i = i0; i < i1; i++) {
          var q2 = P([frames[i].x_m, frames[i].y_m, frames[i].z_m]);
          if (i === i0) ctx.moveTo(q2[0], q2[1]); else ctx.lineTo(q2[0], q2[1]);
        }
        ctx.stroke();
      }
      p.legs.forEach(function (leg, i) {
        line(ctx, P, sub(leg.joint, mul(leg.axis, 1.6)), add(leg.joint, mul(leg.axis, 1.6)), '#222', 5);
        line(ctx, P, leg.joint, leg.elbow, AXIS_COLOURS[i], 6);
        line(ctx, P, sub(leg.elbow, leg.axis), add(leg.elbow, leg.axis), '#444', 3);
        leg.rods.forEach(function (rod) { line(ctx, P, rod[0], rod[1], '#666', 2.5); });
      });
      poly(ctx, P, p.platformTri, 'rgba(200,40,40,0.55)', '#911', 2);
      var c = P(p.platform);
      ctx.fillStyle = '#d00'; ctx.beginPath(); ctx.arc(c[0], c[1], 4, 0, 2 * Math.PI); ctx.fill();
      // The user's force on the handle; the force the device renders on the
      // hand (the reaction the sensor measures, −F_meas); the controller's
      // force reference as the force it wants rendered (−F_ref), if any.
      arrow(ctx, P, p.platform, [f.fx_user_n, f.fy_user_n, f.fz_user_n], '#14963c', 'user');
      arrow(ctx, P, p.platform, [-f.fx_meas_n, -f.fy_meas_n, -f.fz_meas_n], '#e07000', 'rendered');
      arrow(ctx, P, p.platform, [-f.fx_ref_n, -f.fy_ref_n, -f.fz_ref_n], '#8e24aa', 'reference', true);
      return p;
    }

    function fmt3(v, k, d) {
      return '[' + v.map(function (x) { return typeof x === 'number' ? (x * k).toFixed(d) : '—'; }).join(', ') + ']';
    }

    function render() {
      var renderStart = global.performance.now();
      var f = cursor;
      var p = drawScene(f);
      var t0, t1;
      if (mode === 'recording' && frames.length) {
        t0 = frames[0].t_s; t1 = frames[frames.length - 1].t_s;
      } else {
        t1 = f ? Math.max(f.t_s, 2) : 2; t0 = t1 - 2;
      }
      ['position', 'force', 'voltage'].forEach(function (k) {
        drawPlot(canvases[k], rows[k], frames, t0, t1, f ? f.t_s : undefined);
      });
      if (f) {
        stateBadge.textContent = f.state;
        stateBadge.className = 'dv-badge dv-state dv-state-' + f.state;
        var fl = f.faults || [];
        faults.textContent = fl.length ? 'faults: ' + fl.join(', ') : (f.state === 'fault' ? 'fault' : '');
        readout.textContent =
          't        ' + f.t_s.toFixed(3) + ' s\n' +
          'state    ' + f.state + '\n' +
          'x (mm)   ' + fmt3([f.x_m, f.y_m, f.z_m], 1e3, 2) + '\n' +
          'ref (mm) ' + fmt3([f.x_ref_m, f.y_ref_m, f.z_ref_m], 1e3, 2) + '\n' +
          'F meas N ' + fmt3([f.fx_meas_n, f.fy_meas_n, f.fz_meas_n], 1, 3) + '\n' +
          'F user N ' + fmt3([f.fx_user_n, f.fy_user_n, f.fz_user_n], 1, 3) + '\n' +
          'U (V)    ' + fmt3([f.u1_v, f.u2_v, f.u3_v], 1, 2) + '\n' +
          'θ (rad)  ' + fmt3(theta(f), 1, 4);
        if (p) {
          legend.textContent = 'passive θ2/θ3 (rad): ' + p.legs.map(function (l) {
            return l.passive[0].toFixed(3) + '/' + l.passive[1].toFixed(3);
          }).join('  ') + '   — drag to turn, wheel to zoom, double-click to reset';
        }
      }
      if (p) {
        api.drawn = { t_s: f.t_s, platform_m: p.platform, closure_m: p.closure_m, state: f.state };
        api.drawnLog.push(api.drawn);
        if (api.drawnLog.length > 2000) api.drawnLog.shift();
        api.stats.frames_drawn += 1;
      }
      var now = global.performance.now();
      if (p && live.first !== null && !api.stats.run_ended) live.draws += 1;
      api.stats.render_ms = now - renderStart;
      drawTimes.push(now);
      while (drawTimes.length && drawTimes[0] < now - 1000) drawTimes.shift();
      api.stats.fps = drawTimes.length;
    }

    function showAt(t) {
      if (!frames.length) return;
      var i = Math.min(frames.length - 1, Math.max(0, lowerBound(frames, t + 1e-9) - 1));
      cursor = frames[i];
      clock.textContent = 't = ' + cursor.t_s.toFixed(3) + ' s';
      var t0 = frames[0].t_s, t1 = frames[frames.length - 1].t_s;
      slider.value = String(Math.round(1000 * (cursor.t_s - t0) / Math.max(t1 - t0, 1e-9)));
    }

    function loop(now) {
      if (playing && frames.length) {
        if (lastNow !== null) playT += (now - lastNow) / 1000 * Number(speed.value);
        var end = frames[frames.length - 1].t_s;
        if (playT >= end) { playT = end; playing = false; play.textContent = '▶ play'; }
        showAt(playT);
        dirty = true;
      }
      lastNow = now;
      if (dirty) { dirty = false; render(); }
      global.requestAnimationFrame(loop);
    }
    global.requestAnimationFrame(loop);

    play.addEventListener('click', function () {
      if (!frames.length) return;
      if (!playing && playT >= frames[frames.length - 1].t_s) playT = frames[0].t_s;
      playing = !playing; lastNow = null;
      play.textContent = playing ? '❚❚ pause' : '▶ play';
    });
    slider.addEventListener('input', function () {
      if (!frames.length) return;
      var t0 = frames[0].t_s, t1 = frames[frames.length - 1].t_s;
      playT = t0 + (t1 - t0) * Number(slider.value) / 1000;
      playing = false; play.textContent = '▶ play';
      showAt(playT); dirty = true;
    });

    var viewer = {
      controls: controls,
      setup: function (m) { setup = m; rows = plotRows(m); dirty = true; },
      status: function (m) {
        if (m.mode === 'replay') controls.hidden = true;
        title.textContent = 'delta-haptics — ' + (m.strategy || '') + (m.link ? ' on ' + m.link : '');
        notice.textContent = m.message || '';
      },
      connection: function (ok) {
        conn.textContent = ok ? 'connected' : 'disconnected';
        conn.className = 'dv-badge dv-conn ' + (ok ? 'dv-ok' : 'dv-bad');
      },
      reset: function (m) {
        mode = 'live'; replay.hidden = true;
        frames = []; cursor = null; dirty = true;
        api.stats.frames_received = 0; api.stats.first_t_s = null; api.stats.last_t_s = null;
        api.stats.received_t_s = []; api.stats.run_ended = false; api.stats.run = m.run;
        api.stats.dir = m.dir; api.drawnLog = [];
        live = { first: null, last: null, draws: 0 };
        notice.textContent = 'run ' + m.run + ': ' + m.strategy + ', ' + m.scenario + ' on ' + m.link;
      },
      push: function (f) {
        frames.push(f); cursor = f; dirty = true;
        var s = api.stats;
        s.frames_received += 1;
        if (s.first_t_s === null) s.first_t_s = f.t_s;
        var now = global.performance.now();
        if (live.first === null) live.first = now;
        live.last = now;
        s.last_t_s = f.t_s;
        s.received_t_s.push(f.t_s);
      },
      end: function (m) {
        api.stats.run_ended = true; api.stats.summary = m.summary; api.stats.dir = m.dir;
        api.stats.frames_sent = m.frames;
        if (live.first !== null && live.last > live.first) {
          api.stats.live_draws = live.draws;
          api.stats.live_wall_s = (live.last - live.first) / 1000;
          api.stats.draw_rate_hz = live.draws / api.stats.live_wall_s;
        }
        notice.textContent = 'run ' + m.run + (m.stopped ? ' stopped' : ' finished') + ': ' + m.frames +
          ' frames; recorded in ' + m.dir;
        render();
      },
      error: function (m) { notice.textContent = 'error: ' + m.error; },
      notice: function (text) { notice.textContent = text; },
      loadRecording: function (list, info) {
        mode = 'recording'; replay.hidden = false;
        frames = list.slice(); api.stats.recorded_frames = frames.length;
        playT = frames.length ? frames[0].t_s : 0;
        showAt(playT); dirty = true;
        if (info && info.autoplay) { playing = true; lastNow = null; play.textContent = '❚❚ pause'; }
      },
      /** Shows the recorded frame at time t (s) and draws it now. */
      seek: function (t) { playing = false; play.textContent = '▶ play'; playT = t; showAt(t); render(); return api.drawn; }
    };
    api.viewer = viewer;
    api.seek = viewer.seek;
    api.kinematics = { forwardKinematics: forwardKinematics, passiveAngles: passiveAngles, pose: pose };
    return viewer;
  }

  global.deltaView = global.deltaView || {};
  global.deltaView.errors = global.deltaView.errors || [];
  global.addEventListener('error', function (e) { global.deltaView.errors.push(String(e.message)); });
  global.DeltaViewer = { create: create };
})(window);
