/*
 * rhoplan viewer: replays a rhoplan trace (embedded above as JSON) on a 2D canvas.
 *
 * The map's obstacles live in a layer of one pixel per cell, kept up to date incrementally
 * (only the cells a step changes are repainted) and drawn scaled in one call; robots, targets,
 * trails and planned paths are drawn in one path per palette colour. Errors are reported in
 * the page: the title becomes "rhoplan-error: ..." and body[data-status] "error", so that a
 * headless browser can detect them; after a clean start data-status is "ok" and
 * body[data-step] is the step shown (and, with lifelong tasks, body[data-tasks] the tasks finished
 * up to it).
 *
 * URL parameters: step=N, autoplay=1, until=N, speed=N, loop=1, trails=0|1, trail=N|all,
 * plans=0|1, ids=0|1, markers=0|1, fov=K, bench=N (see docs/display.md).
 */
(function () {
  'use strict';

  var errors = [];
  function fail(message) {
    errors.push(String(message));
    document.title = 'rhoplan-error: ' + errors[0];
    document.body.setAttribute('data-status', 'error');
    var box = document.getElementById('errors');
    if (box) {
      box.textContent = errors.join('\n');
      box.hidden = false;
    }
  }
  window.addEventListener('error', function (ev) {
    fail(ev.message || 'script error');
  });
  window.addEventListener('unhandledrejection', function (ev) {
    fail('unhandled rejection: ' + ev.reason);
  });
  var consoleError = console.error;
  console.error = function () {
    fail(Array.prototype.join.call(arguments, ' '));
    consoleError.apply(console, arguments);
  };

  function byId(id) {
    var e = document.getElementById(id);
    if (!e) {
      throw new Error('missing element #' + id);
    }
    return e;
  }

  function rgbOf(hex) {
    var v = parseInt(hex.slice(1), 16);
    return [(v >> 16) & 255, (v >> 8) & 255, v & 255];
  }

  function main() {
    var S = JSON.parse(byId('rhoplan-style').textContent);
    var T = JSON.parse(byId('rhoplan-trace').textContent);
    var W = T.width, H = T.height, n = T.robots.length, last = T.steps.length;
    var P = S.robots.length;
    var params = new URLSearchParams(window.location.search);

    function intParam(name, fallback) {
      var v = params.get(name);
      if (v === null || v === '') {
        return fallback;
      }
      var x = parseInt(v, 10);
      return isNaN(x) ? fallback : x;
    }
    function flagParam(name, fallback) {
      var v = params.get(name);
      if (v === null) {
        return fallback;
      }
      return v !== '0' && v !== 'false' && v !== 'off';
    }

    /* Heading letters of robots that turn, as directions on the canvas (rows down). */
    var HEADING = { E: [1, 0], S: [0, 1], W: [-1, 0], N: [0, -1] };

    /* Positions as one flat array: (t * n + k) * 2 -> x, y. */
    var pos = new Int32Array((last + 1) * n * 2);
    var k, t, i;
    for (k = 0; k < n; k++) {
      pos[2 * k] = T.robots[k].start[0];
      pos[2 * k + 1] = T.robots[k].start[1];
    }
    for (t = 1; t <= last; t++) {
      var ps = T.steps[t - 1].positions;
      var base = t * n * 2;
      for (k = 0; k < n; k++) {
        pos[base + 2 * k] = ps[k][0];
        pos[base + 2 * k + 1] = ps[k][1];
      }
    }

    /* Running totals of cs and cf, null when the trace has none. */
    function totals(field) {
      var any = false, sums = new Float64Array(last + 1);
      for (var t = 1; t <= last; t++) {
        var v = T.steps[t - 1][field];
        if (v !== undefined && v !== null) {
          any = true;
        } else {
          v = 0;
        }
        sums[t] = sums[t - 1] + v;
      }
      return any ? sums : null;
    }
    var csSum = totals('cs'), cfSum = totals('cf');

    /* Lifelong tasks. A task finished at step t ends on the robot's target of frame t; its
       next target is the robot's target from frame t + 1 on. tgt holds every robot's target
       with the tasks of steps 1 .. tgtAt applied (the frame of step tgtAt + 1), walked both
       ways like the map: taskPrev[i] keeps the targets step i + 1's tasks replaced.
       taskSum[t] counts the tasks finished over steps 1 .. t. */
    var lifelong = !!(T.info && T.info.tasks === 'lifelong');
    var diverts = !!(T.info && T.info.motion && T.info.motion !== 'hold');
    var tgt = new Int32Array(n * 2);
    for (k = 0; k < n; k++) {
      tgt[2 * k] = T.robots[k].target[0];
      tgt[2 * k + 1] = T.robots[k].target[1];
    }
    var taskPrev = [], taskSum = new Int32Array(last + 1);
    (function () {
      var cur = Int32Array.from(tgt);
      for (var i = 0; i < last; i++) {
        var tasks = T.steps[i].tasks || [];
        var prev = new Int32Array(tasks.length * 2);
        for (var j = 0; j < tasks.length; j++) {
          var r = tasks[j].robot;
          prev[2 * j] = cur[2 * r];
          prev[2 * j + 1] = cur[2 * r + 1];
          cur[2 * r] = tasks[j].target[0];
          cur[2 * r + 1] = tasks[j].target[1];
        }
        if (tasks.length > 0) {
          lifelong = true;
        }
        taskPrev.push(prev);
        taskSum[i + 1] = taskSum[i] + tasks.length;
      }
    })();
    var tgtAt = 0;
    function seekTargets(t) {
      var want = Math.max(0, t - 1), tasks, j;
      while (tgtAt < want) {
        tasks = T.steps[tgtAt].tasks || [];
        for (j = 0; j < tasks.length; j++) {
          tgt[2 * tasks[j].robot] = tasks[j].target[0];
          tgt[2 * tasks[j].robot + 1] = tasks[j].target[1];
        }
        tgtAt++;
      }
      while (tgtAt > want) {
        tgtAt--;
        tasks = T.steps[tgtAt].tasks || [];
        var prev = taskPrev[tgtAt];
        for (j = tasks.length - 1; j >= 0; j--) {
          tgt[2 * tasks[j].robot] = prev[2 * j];
          tgt[2 * tasks[j].robot + 1] = prev[2 * j + 1];
        }
      }
    }

    /* Robots grouped by palette colour, so that each group is drawn as one path. */
    var groups = [];
    for (i = 0; i < P; i++) {
      groups.push([]);
    }
    for (k = 0; k < n; k++) {
      groups[k % P].push(k);
    }

    /* The obstacle layer: one pixel per cell. */
    var blocked = new Uint8Array(W * H);
    T.obstacles.forEach(function (c) {
      blocked[c[1] * W + c[0]] = 1;
    });
    var mapAt = 0;
    var layer = document.createElement('canvas');
    layer.width = W;
    layer.height = H;
    var lctx = layer.getContext('2d');
    var image = lctx.createImageData(W, H);
    var px = image.data;
    var cBg = rgbOf(S.background), cOb = rgbOf(S.obstacle);
    var cAp = rgbOf(S.appeared), cVa = rgbOf(S.vanished);
    function paint(cell, c) {
      var j = cell * 4;
      px[j] = c[0];
      px[j + 1] = c[1];
      px[j + 2] = c[2];
      px[j + 3] = 255;
    }
    for (i = 0; i < W * H; i++) {
      paint(i, blocked[i] ? cOb : cBg);
    }
    function setCells(cells, value) {
      for (var j = 0; j < cells.length; j++) {
        var cell = cells[j][1] * W + cells[j][0];
        blocked[cell] = value;
        paint(cell, value ? cOb : cBg);
      }
    }
    var marked = [];
    function markStep(t) {
      for (var j = 0; j < marked.length; j++) {
        paint(marked[j], blocked[marked[j]] ? cOb : cBg);
      }
      marked = [];
      if (t < 1) {
        return;
      }
      var s = T.steps[t - 1];
      s.added.forEach(function (c) {
        var cell = c[1] * W + c[0];
        marked.push(cell);
        paint(cell, cAp);
      });
      s.removed.forEach(function (c) {
        var cell = c[1] * W + c[0];
        marked.push(cell);
        paint(cell, cVa);
      });
    }
    function seekMap(t) {
      while (mapAt < t) {
        var s = T.steps[mapAt];
        setCells(s.removed, 0);
        setCells(s.added, 1);
        mapAt++;
      }
      while (mapAt > t) {
        var b = T.steps[mapAt - 1];
        setCells(b.added, 0);
        setCells(b.removed, 1);
        mapAt--;
      }
      markStep(t);
      lctx.putImageData(image, 0, 0);
    }

    /* Controls. */
    var canvas = byId('map'), ctx = canvas.getContext('2d');
    var stage = byId('stage');
    var scrub = byId('scrub'), playButton = byId('play');
    var speedBox = byId('speed'), trailLen = byId('traillen');
    var boxes = {
      trails: byId('trails'),
      plans: byId('plans'),
      ids: byId('ids'),
      markers: byId('markers'),
      loop: byId('loop')
    };
    var heavy = n * last > 20000;
    boxes.trails.checked = flagParam('trails', true);
    boxes.plans.checked = flagParam('plans', true);
    boxes.ids.checked = flagParam('ids', true);
    boxes.markers.checked = flagParam('markers', true);
    boxes.loop.checked = flagParam('loop', false);
    var trailParam = params.get('trail');
    trailLen.value = trailParam !== null ? trailParam : (heavy ? '20' : 'all');
    if (trailLen.selectedIndex < 0) {
      var opt = document.createElement('option');
      opt.value = trailParam;
      opt.textContent = trailParam;
      trailLen.appendChild(opt);
      trailLen.value = trailParam;
    }
    var speed = intParam('speed', 10);
    if (speed < 1) {
      speed = 1;
    }
    speedBox.value = String(speed);
    if (speedBox.selectedIndex < 0) {
      var sopt = document.createElement('option');
      sopt.value = String(speed);
      sopt.textContent = String(speed);
      speedBox.appendChild(sopt);
      speedBox.value = String(speed);
    }
    scrub.max = String(last);
    /* The field-of-view selector, offered when the trace holds views. */
    var fovBox = byId('fov');
    var hasViews = T.steps.some(function (s) {
      return s.views !== undefined && s.views !== null;
    });
    if (hasViews) {
      byId('fovbox').hidden = false;
      for (k = 0; k < n; k++) {
        var fopt = document.createElement('option');
        fopt.value = String(k);
        fopt.textContent = 'robot ' + k;
        fovBox.appendChild(fopt);
      }
      var fovParam = intParam('fov', -1);
      if (fovParam >= 0 && fovParam < n) {
        fovBox.value = String(fovParam);
      }
    }

    var state = {
      t: Math.max(0, Math.min(last, intParam('step', 0))),
      playing: false,
      until: intParam('until', -1)
    };

    /* The view: cell size in CSS pixels and the map's top-left corner. */
    var view = { cell: 1, x: 0, y: 0, fit: true };
    var dpr = 1, cssW = 1, cssH = 1;
    function resize() {
      dpr = window.devicePixelRatio || 1;
      cssW = Math.max(1, stage.clientWidth);
      cssH = Math.max(1, stage.clientHeight);
      canvas.width = Math.round(cssW * dpr);
      canvas.height = Math.round(cssH * dpr);
      if (view.fit) {
        fit();
      }
    }
    function fit() {
      var pad = 8;
      view.cell = Math.max(0.05, Math.min((cssW - 2 * pad) / W, (cssH - 2 * pad) / H));
      view.x = (cssW - W * view.cell) / 2;
      view.y = (cssH - H * view.cell) / 2;
      view.fit = true;
    }
    function zoom(factor, cx, cy) {
      var c = Math.max(0.05, Math.min(200, view.cell * factor));
      var f = c / view.cell;
      view.x = cx - (cx - view.x) * f;
      view.y = cy - (cy - view.y) * f;
      view.cell = c;
      view.fit = false;
      draw();
    }

    function trailSteps() {
      var v = trailLen.value;
      return v === 'all' ? Infinity : Math.max(0, parseInt(v, 10) || 0);
    }

    /* A polyline through cell centres that adds only its corners to the current path (a
       straight run of unit moves is one segment, a wait none). */
    var line = {
      c: 1, ox: 0, oy: 0, x: 0, y: 0, dx: 0, dy: 0, open: false,
      view: function (c, ox, oy) {
        this.c = c;
        this.ox = ox + c / 2;
        this.oy = oy + c / 2;
      },
      start: function (x, y) {
        ctx.moveTo(this.ox + x * this.c, this.oy + y * this.c);
        this.x = x;
        this.y = y;
        this.open = false;
      },
      to: function (x, y) {
        var dx = x - this.x, dy = y - this.y;
        if (dx === 0 && dy === 0) {
          return;
        }
        if (this.open && (dx * this.dy !== dy * this.dx || dx * this.dx + dy * this.dy < 0)) {
          ctx.lineTo(this.ox + this.x * this.c, this.oy + this.y * this.c);
        }
        this.dx = dx;
        this.dy = dy;
        this.x = x;
        this.y = y;
        this.open = true;
      },
      end: function () {
        if (this.open) {
          ctx.lineTo(this.ox + this.x * this.c, this.oy + this.y * this.c);
        }
        this.open = false;
      }
    };

    /* Drawing. */
    var frames = 0, fpsStart = performance.now();
    function draw() {
      var t = state.t;
      var c = view.cell, ox = view.x, oy = view.y, half = c / 2;
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.fillStyle = '#f0f0f0';
      ctx.fillRect(0, 0, cssW, cssH);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(layer, ox, oy, W * c, H * c);
      ctx.strokeStyle = S.border;
      ctx.lineWidth = 1;
      ctx.strokeRect(ox - 0.5, oy - 0.5, W * c + 1, H * c + 1);
      var step = t > 0 ? T.steps[t - 1] : null;
      /* The field of view of the chosen robot: a tint over the cells it saw. */
      if (fovBox.value !== '' && step && step.views) {
        var spans = step.views[parseInt(fovBox.value, 10)] || [];
        ctx.globalAlpha = 0.55;
        ctx.fillStyle = S.field_of_view;
        spans.forEach(function (sp) {
          ctx.fillRect(ox + sp[1] * c, oy + sp[0] * c, (sp[2] - sp[1] + 1) * c, c);
        });
        ctx.globalAlpha = 1;
      }
      if (c >= S.grid_min_scale) {
        drawGrid(c, ox, oy);
      }
      var j, g, list, k, base, x, y;
      base = t * n * 2;
      /* Tasks finished at this step: their cells light up (and get a ring, below). */
      var finished = (boxes.markers.checked && step && step.tasks) || [];
      if (finished.length > 0) {
        ctx.fillStyle = S.task_done;
        finished.forEach(function (task) {
          var b = base + 2 * task.robot;
          ctx.fillRect(ox + pos[b] * c, oy + pos[b + 1] * c, c, c);
        });
      }
      line.view(c, ox, oy);
      ctx.lineCap = 'round';
      ctx.lineJoin = 'round';
      /* Planned remaining paths. */
      if (boxes.plans.checked && step && step.plans) {
        ctx.globalAlpha = S.plan_alpha;
        ctx.lineWidth = Math.max(1, c / 8);
        for (g = 0; g < P; g++) {
          list = groups[g];
          ctx.beginPath();
          for (j = 0; j < list.length; j++) {
            var plan = step.plans[list[j]];
            for (var q = 0; q < plan.length; q++) {
              if (q === 0) {
                line.start(plan[q][0], plan[q][1]);
              } else {
                line.to(plan[q][0], plan[q][1]);
              }
            }
            line.end();
          }
          ctx.strokeStyle = S.robots[g];
          ctx.stroke();
        }
        ctx.globalAlpha = 1;
      }
      /* Trails. */
      if (boxes.trails.checked) {
        var from = Math.max(0, t - trailSteps());
        if (from < t) {
          ctx.lineWidth = Math.max(1, c / 5);
          for (g = 0; g < P; g++) {
            list = groups[g];
            ctx.beginPath();
            for (j = 0; j < list.length; j++) {
              k = list[j];
              for (var s = from; s <= t; s++) {
                base = (s * n + k) * 2;
                if (s === from) {
                  line.start(pos[base], pos[base + 1]);
                } else {
                  line.to(pos[base], pos[base + 1]);
                }
              }
              line.end();
            }
            ctx.strokeStyle = S.robots[g];
            ctx.stroke();
          }
        }
      }
      /* Targets: each robot's current one. */
      var inset = c / 8;
      ctx.lineWidth = Math.max(1, c / 8);
      for (g = 0; g < P; g++) {
        list = groups[g];
        ctx.beginPath();
        for (j = 0; j < list.length; j++) {
          k = list[j];
          ctx.rect(ox + tgt[2 * k] * c + inset, oy + tgt[2 * k + 1] * c + inset, c - 2 * inset, c - 2 * inset);
        }
        if (c >= 4) {
          ctx.strokeStyle = S.robots[g];
          ctx.stroke();
        } else {
          ctx.fillStyle = S.robots[g];
          ctx.fill();
        }
      }
      /* Robots. */
      var r = c * 0.4;
      base = t * n * 2;
      for (g = 0; g < P; g++) {
        list = groups[g];
        ctx.beginPath();
        for (j = 0; j < list.length; j++) {
          k = list[j];
          x = ox + pos[base + 2 * k] * c + half;
          y = oy + pos[base + 2 * k + 1] * c + half;
          if (c >= 4) {
            ctx.moveTo(x + r, y);
            ctx.arc(x, y, r, 0, 2 * Math.PI);
          } else {
            ctx.rect(x - half, y - half, c, c);
          }
        }
        ctx.fillStyle = S.robots[g];
        ctx.fill();
        if (c >= 6) {
          ctx.lineWidth = 1;
          ctx.strokeStyle = S.robot_outline;
          ctx.stroke();
        }
      }
      /* Headings of robots that turn: an arrowhead on the rim, the way the robot faces. */
      var hd = t === 0 ? T.headings : T.steps[t - 1].headings;
      if (hd && c >= 6) {
        ctx.beginPath();
        for (k = 0; k < n; k++) {
          var d = HEADING[hd.charAt(k)];
          if (!d) {
            continue;
          }
          x = ox + pos[base + 2 * k] * c + half;
          y = oy + pos[base + 2 * k + 1] * c + half;
          ctx.moveTo(x + d[0] * r / 2, y + d[1] * r / 2);
          ctx.lineTo(x + d[0] * r, y + d[1] * r);
          ctx.moveTo(x + d[0] * r - d[1] * r * 0.45 - d[0] * r * 0.45, y + d[1] * r + d[0] * r * 0.45 - d[1] * r * 0.45);
          ctx.lineTo(x + d[0] * r, y + d[1] * r);
          ctx.lineTo(x + d[0] * r + d[1] * r * 0.45 - d[0] * r * 0.45, y + d[1] * r - d[0] * r * 0.45 - d[1] * r * 0.45);
        }
        ctx.lineWidth = Math.max(1, c / 10);
        ctx.strokeStyle = S.robot_outline;
        ctx.stroke();
      }
      /* Ids. */
      if (boxes.ids.checked && c >= S.label_min_scale) {
        ctx.font = Math.round(c * (n > 99 ? 0.4 : 0.55)) + 'px sans-serif';
        ctx.textAlign = 'center';
        ctx.textBaseline = 'middle';
        for (k = 0; k < n; k++) {
          var rgb = rgbOf(S.robots[k % P]);
          ctx.fillStyle = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2] > 150 ? '#000000' : '#ffffff';
          ctx.fillText(String(k), ox + pos[base + 2 * k] * c + half, oy + pos[base + 2 * k + 1] * c + half);
        }
      }
      /* Markers: collisions found at this step, safety waits. */
      if (boxes.markers.checked && step) {
        var arm = Math.max(1.5, c * 0.4);
        ctx.lineCap = 'butt';
        [true, false].forEach(function (resolved) {
          ctx.beginPath();
          (step.collisions || []).forEach(function (col) {
            if (col.resolved !== resolved) {
              return;
            }
            var cx = ox + col.cell[0] * c + half, cy = oy + col.cell[1] * c + half;
            ctx.moveTo(cx - arm, cy - arm);
            ctx.lineTo(cx + arm, cy + arm);
            ctx.moveTo(cx - arm, cy + arm);
            ctx.lineTo(cx + arm, cy - arm);
          });
          ctx.lineWidth = Math.max(1, c / 6) + (resolved ? 0 : 1);
          ctx.strokeStyle = resolved ? S.collision_resolved : S.collision_open;
          ctx.stroke();
        });
        ctx.beginPath();
        (step.safety_waits || []).forEach(function (k) {
          var cx = ox + pos[base + 2 * k] * c + half, cy = oy + pos[base + 2 * k + 1] * c + half;
          var rr = Math.max(2, c * 0.6);
          ctx.moveTo(cx + rr, cy);
          ctx.arc(cx, cy, rr, 0, 2 * Math.PI);
        });
        ctx.lineWidth = Math.max(1.5, c / 6);
        ctx.strokeStyle = S.safety_wait;
        ctx.stroke();
        ctx.beginPath();
        finished.forEach(function (task) {
          var b = base + 2 * task.robot;
          var cx = ox + pos[b] * c + half, cy = oy + pos[b + 1] * c + half;
          var rr = Math.max(3, c * 0.75);
          ctx.moveTo(cx + rr, cy);
          ctx.arc(cx, cy, rr, 0, 2 * Math.PI);
        });
        ctx.lineWidth = Math.max(2, c / 5);
        ctx.strokeStyle = S.task_done;
        ctx.stroke();
      }
      frames++;
    }

    function drawGrid(c, ox, oy) {
      var x0 = Math.max(0, Math.floor(-ox / c)), x1 = Math.min(W, Math.ceil((cssW - ox) / c));
      var y0 = Math.max(0, Math.floor(-oy / c)), y1 = Math.min(H, Math.ceil((cssH - oy) / c));
      ctx.beginPath();
      for (var x = x0; x <= x1; x++) {
        ctx.moveTo(Math.round(ox + x * c) + 0.5, oy + y0 * c);
        ctx.lineTo(Math.round(ox + x * c) + 0.5, oy + y1 * c);
      }
      for (var y = y0; y <= y1; y++) {
        ctx.moveTo(ox + x0 * c, Math.round(oy + y * c) + 0.5);
        ctx.lineTo(ox + x1 * c, Math.round(oy + y * c) + 0.5);
      }
      ctx.lineWidth = 1;
      ctx.strokeStyle = S.grid;
      ctx.stroke();
    }

    /* The header figures. */
    var info = byId('info'), stepno = byId('stepno');
    var policy = T.info ? T.info.policy : '\u2013';
    function pct(v) {
      return v === undefined || v === null ? '\u2013' : (Math.round(v * 1000) / 1000) + ' %';
    }
    function rangeText(range) {
      if (!range || range.length === 0) {
        return '\u2013';
      }
      var lo = Infinity, hi = -Infinity, unlimited = false;
      range.forEach(function (r) {
        if (r === null) {
          unlimited = true;
        } else {
          lo = Math.min(lo, r);
          hi = Math.max(hi, r);
        }
      });
      var top = unlimited ? '\u221E' : String(hi);
      if (lo === Infinity) {
        return '\u221E';
      }
      return lo === hi && !unlimited ? String(lo) : lo + '\u2026' + top;
    }
    function span(text) {
      var e = document.createElement('span');
      e.textContent = text;
      return e;
    }
    function updateInfo() {
      var t = state.t, s = t > 0 ? T.steps[t - 1] : null;
      var resolved = 0, arrived = 0;
      var cols = (s && s.collisions) || [];
      cols.forEach(function (c) {
        if (c.resolved) {
          resolved++;
        }
      });
      for (var k = 0; k < n; k++) {
        var b = (t * n + k) * 2;
        if (pos[b] === tgt[2 * k] && pos[b + 1] === tgt[2 * k + 1]) {
          arrived++;
        }
      }
      var items = [
        'step ' + t + ' / ' + last,
        '\u03C9 ' + pct(T.info ? T.info.change_rate : null),
        '\u03C9\u0302 ' + pct(s ? s.omega_hat : null),
        'policy ' + policy,
        '\u03C1 ' + rangeText(s ? s.range : null),
        'cs ' + (csSum ? csSum[t] : '\u2013'),
        'cf ' + (cfSum ? cfSum[t] : '\u2013'),
        'collisions ' + cols.length + ' (' + resolved + ' resolved)',
        'safety waits ' + ((s && s.safety_waits) || []).length
      ];
      /* A motion layer that moves robots off their paths counts them apart. */
      if (diverts) {
        items.push('diversions ' + ((s && s.diversions) || []).length);
      }
      items.push(
        /* With lifelong tasks the throughput takes the place of the arrivals. */
        lifelong
          ? 'tasks done ' + taskSum[t] + ' (+' + (taskSum[t] - (t > 0 ? taskSum[t - 1] : 0)) + ')'
          : 'arrived ' + arrived + ' / ' + n
      );
      info.replaceChildren.apply(info, items.map(span));
      stepno.textContent = t + ' / ' + last;
      scrub.value = String(t);
      document.body.setAttribute('data-step', String(t));
      if (lifelong) {
        document.body.setAttribute('data-tasks', String(taskSum[t]));
      }
    }

    /* Stepping and playing. */
    var pending = false;
    function redraw() {
      if (!pending) {
        pending = true;
        window.requestAnimationFrame(function () {
          pending = false;
          draw();
        });
      }
    }
    function setStep(t, now) {
      state.t = Math.max(0, Math.min(last, t));
      seekMap(state.t);
      seekTargets(state.t);
      updateInfo();
      if (now) {
        draw();
      } else {
        redraw();
      }
    }
    var clock = null, carry = 0;
    function setPlaying(on) {
      state.playing = on;
      playButton.textContent = on ? '\u25AE\u25AE pause' : '\u25B6 play';
      document.body.setAttribute('data-playing', on ? '1' : '0');
      if (on) {
        if (state.t >= last && !boxes.loop.checked) {
          setStep(0, true);
        }
        clock = null;
        carry = 0;
        frames = 0;
        fpsStart = performance.now();
        window.setTimeout(tick, 0);
      }
    }
    /* Playing runs on a timer of about 60 ticks per second (timers, unlike animation frames,
       also run in a headless browser under virtual time); each tick draws at most once. */
    function tick() {
      if (!state.playing) {
        return;
      }
      var now = performance.now();
      if (clock === null) {
        clock = now;
      }
      carry += (now - clock) / 1000 * speed;
      clock = now;
      var advance = Math.floor(carry);
      if (advance > 0) {
        carry -= advance;
        var next = state.t + advance, stop = false;
        if (state.until >= 0 && state.t < state.until && next >= state.until) {
          next = state.until;
          stop = true;
        } else if (next > last) {
          if (boxes.loop.checked) {
            next = next % (last + 1);
          } else {
            next = last;
            stop = true;
          }
        }
        setStep(next, true);
        if (stop) {
          setPlaying(false);
          return;
        }
      }
      var elapsed = now - fpsStart;
      if (elapsed >= 1000) {
        byId('fps').textContent = Math.round(frames * 1000 / elapsed) + ' fps';
        frames = 0;
        fpsStart = now;
      }
      window.setTimeout(tick, 1000 / 60);
    }

    playButton.addEventListener('click', function () {
      setPlaying(!state.playing);
    });
    byId('first').addEventListener('click', function () {
      setStep(0);
    });
    byId('last').addEventListener('click', function () {
      setStep(last);
    });
    byId('back').addEventListener('click', function () {
      setPlaying(false);
      setStep(state.t - 1);
    });
    byId('forward').addEventListener('click', function () {
      setPlaying(false);
      setStep(state.t + 1);
    });
    scrub.addEventListener('input', function () {
      setStep(parseInt(scrub.value, 10) || 0);
    });
    speedBox.addEventListener('change', function () {
      speed = parseInt(speedBox.value, 10) || 10;
    });
    [boxes.trails, boxes.plans, boxes.ids, boxes.markers, trailLen, fovBox].forEach(function (b) {
      b.addEventListener('change', redraw);
    });
    byId('zoomin').addEventListener('click', function () {
      zoom(1.25, cssW / 2, cssH / 2);
    });
    byId('zoomout').addEventListener('click', function () {
      zoom(0.8, cssW / 2, cssH / 2);
    });
    byId('fit').addEventListener('click', function () {
      fit();
      draw();
    });
    canvas.addEventListener('wheel', function (ev) {
      ev.preventDefault();
      var rect = canvas.getBoundingClientRect();
      zoom(Math.exp(-ev.deltaY * 0.0015), ev.clientX - rect.left, ev.clientY - rect.top);
    }, { passive: false });
    var drag = null;
    canvas.addEventListener('pointerdown', function (ev) {
      drag = { x: ev.clientX, y: ev.clientY, vx: view.x, vy: view.y };
      canvas.setPointerCapture(ev.pointerId);
      canvas.classList.add('dragging');
    });
    canvas.addEventListener('pointermove', function (ev) {
      if (drag) {
        view.x = drag.vx + ev.clientX - drag.x;
        view.y = drag.vy + ev.clientY - drag.y;
        view.fit = false;
        redraw();
      }
    });
    function endDrag() {
      drag = null;
      canvas.classList.remove('dragging');
    }
    canvas.addEventListener('pointerup', endDrag);
    canvas.addEventListener('pointercancel', endDrag);
    window.addEventListener('keydown', function (ev) {
      if (ev.target && ev.target.tagName === 'SELECT') {
        return;
      }
      var handled = true;
      switch (ev.key) {
        case ' ':
          setPlaying(!state.playing);
          break;
        case 'ArrowLeft':
          setPlaying(false);
          setStep(state.t - 1);
          break;
        case 'ArrowRight':
          setPlaying(false);
          setStep(state.t + 1);
          break;
        case 'Home':
          setStep(0);
          break;
        case 'End':
          setStep(last);
          break;
        case '+':
        case '=':
          zoom(1.25, cssW / 2, cssH / 2);
          break;
        case '-':
          zoom(0.8, cssW / 2, cssH / 2);
          break;
        case '0':
          fit();
          draw();
          break;
        default:
          handled = false;
      }
      if (handled) {
        ev.preventDefault();
      }
    });
    window.addEventListener('resize', function () {
      resize();
      draw();
    });

    /* The legend. */
    var legend = byId('legend');
    function item(label, css) {
      var e = document.createElement('span');
      e.className = 'item';
      var sw = document.createElement('span');
      sw.className = 'swatch';
      Object.keys(css).forEach(function (key) {
        sw.style[key] = css[key];
      });
      e.appendChild(sw);
      e.appendChild(document.createTextNode(label));
      legend.appendChild(e);
    }
    var r0 = S.robots[0];
    item('obstacle', { background: S.obstacle });
    item('new obstacle', { background: S.appeared });
    item('freed cell', { background: S.vanished });
    item('robot', { background: r0, borderRadius: '50%', border: '1px solid ' + S.robot_outline });
    item('target', { border: '2px solid ' + r0 });
    item('trail', { height: '3px', background: r0 });
    item('planned path', { height: '2px', background: r0, opacity: String(S.plan_alpha) });
    item('collision, resolved', { background: 'linear-gradient(45deg, transparent 43%, ' + S.collision_resolved + ' 43%, ' + S.collision_resolved + ' 57%, transparent 57%)' });
    item('collision, open', { background: 'linear-gradient(45deg, transparent 40%, ' + S.collision_open + ' 40%, ' + S.collision_open + ' 60%, transparent 60%)' });
    item('safety wait', { borderRadius: '50%', border: '2px solid ' + S.safety_wait });
    if (lifelong) {
      item('task finished', { background: S.task_done, borderRadius: '50%' });
    }

    /* Start. */
    resize();
    setStep(state.t, true);
    document.body.setAttribute('data-status', 'ok');
    document.body.setAttribute('data-ready-ms', performance.now().toFixed(0));

    var bench = intParam('bench', 0);
    if (bench > 0) {
      var start = performance.now();
      for (i = 0; i < bench; i++) {
        setStep((state.t + 1) % (last + 1), true);
        ctx.getImageData(0, 0, 1, 1);
      }
      var ms = (performance.now() - start) / bench;
      document.body.setAttribute('data-bench-ms', ms.toFixed(2));
    }
    if (flagParam('autoplay', false)) {
      setPlaying(true);
    }
  }

  try {
    main();
  } catch (e) {
    fail(e && e.stack ? e.stack : e);
  }
})();
