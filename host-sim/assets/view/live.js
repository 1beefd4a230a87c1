/* The live page of `host-sim view`: feeds the viewer from the WebSocket
 * (/ws) and drives the controls (POST /api/start, /api/stop, /api/estop). */
(function () {
  'use strict';
  var viewer = window.DeltaViewer.create(document.getElementById('delta-view'), { mode: 'live' });
  var box = viewer.controls;
  var pick = document.createElement('select');
  pick.className = 'dv-strategy';
  var start = document.createElement('button');
  start.textContent = 'Start run';
  start.className = 'dv-start';
  var stop = document.createElement('button');
  stop.textContent = 'Stop';
  stop.className = 'dv-stop';
  var estop = document.createElement('button');
  estop.textContent = 'EMERGENCY STOP';
  estop.className = 'dv-estop';
  box.append(pick, start, stop, estop);

  function post(path, body, confirmed) {
    return fetch(path, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify(body || {})
    }).then(function (r) { return r.json(); }).then(function (j) {
      if (!j.ok) viewer.notice(j.error);
      else if (confirmed) viewer.notice(confirmed);
    }).catch(function (e) { viewer.notice('request failed: ' + e); });
  }
  start.addEventListener('click', function () { post('/api/start', { strategy: pick.value }); });
  stop.addEventListener('click', function () { post('/api/stop'); });
  estop.addEventListener('click', function () {
    viewer.notice('emergency stop sent…');
    post('/api/estop', null, 'emergency stop delivered to the controller (confirmed by the link)');
  });

  function running(on) {
    start.disabled = on; pick.disabled = on; stop.disabled = !on; estop.disabled = !on;
  }
  running(false);

  function connect() {
    var ws = new WebSocket('ws://' + location.host + '/ws');
    ws.onopen = function () { viewer.connection(true); };
    ws.onclose = function () {
      viewer.connection(false);
      setTimeout(connect, 1000);
    };
    ws.onmessage = function (e) {
      var m = JSON.parse(e.data);
      switch (m.type) {
        case undefined: viewer.push(m); break;
        case 'setup':
          viewer.setup(m);
          if (!pick.options.length) {
            m.strategies.forEach(function (s) {
              var o = document.createElement('option');
              o.value = s; o.textContent = s; pick.append(o);
            });
          }
          pick.value = m.strategy;
          break;
        case 'status':
          viewer.status(m);
          running(m.running);
          if (m.mode === 'replay') box.hidden = true;
          break;
        case 'run': viewer.reset(m); running(true); break;
        case 'end': viewer.end(m); break;
        case 'error': viewer.error(m); break;
        case 'recording': viewer.loadRecording(m.frames, { autoplay: false }); break;
        default: break;
      }
    };
  }
  connect();
})();
