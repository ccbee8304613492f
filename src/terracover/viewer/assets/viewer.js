/* terracover run viewer: draws a run's data (the JSON in #tc-data) on a canvas; uPlot charts. */
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("tc-data").textContent);

  function bytes(b64) {
    var s = atob(b64), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u;
  }
  function f32(b64) { var u = bytes(b64); return new Float32Array(u.buffer, 0, u.length >> 2); }

  var n = D.robots.n, F = D.frames.step.length;
  var P = f32(D.positions), H = f32(D.h), S = f32(D.speed), FL = bytes(D.flags);
  var TH = D.heading ? f32(D.heading) : null; // unicycles: heading (rad) of each pose
  var SPECIES_COLORS = ["#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
    "#e377c2", "#17becf"];
  var TERRAIN_COLORS = ["#b8a27a", "#5d9ccf", "#8fbf73", "#c193d4", "#e8b36f", "#9c9c9c",
    "#d67b7b", "#6fc4b8"];
  // terrains coloured by what their names say (water blue, ground tan, ...), else in turn
  var TERRAIN_HINTS = [[/water|lake|river|pond|sea|ocean|wet/i, "#5d9ccf"],
    [/ground|land|soil|dirt|earth|floor|road/i, "#b8a27a"], [/grass|field|meadow|forest/i, "#8fbf73"],
    [/sand|beach|desert/i, "#e8cf8f"], [/mud|swamp|marsh/i, "#8c7a5b"], [/rock|stone|gravel|hill/i, "#9c9c9c"],
    [/ice|snow/i, "#d6ecf5"]];
  var terrainColors = (function () {
    var used = {}, out = [], k = 0;
    D.terrains.forEach(function (t, i) {
      out[i] = null;
      for (var h = 0; h < TERRAIN_HINTS.length; h++) {
        if (TERRAIN_HINTS[h][0].test(t.name) && !used[TERRAIN_HINTS[h][1]]) {
          out[i] = TERRAIN_HINTS[h][1]; used[out[i]] = true; break;
        }
      }
    });
    D.terrains.forEach(function (t, i) {
      while (out[i] === null) {
        var c = TERRAIN_COLORS[k++ % TERRAIN_COLORS.length];
        if (!used[c] || k > 2 * TERRAIN_COLORS.length) { out[i] = c; used[c] = true; }
      }
    });
    return out;
  })();
  function spColor(i) { return SPECIES_COLORS[D.robots.species[i] % SPECIES_COLORS.length]; }

  var $ = function (id) { return document.getElementById(id); };
  var canvas = $("arena"), ctx = canvas.getContext("2d");
  var slider = $("slider"), playBtn = $("play"), speedSel = $("speed");
  var frame = 0, playing = false, selected = -1, hover = -1;
  var A = D.arena; // xmin, xmax, ymin, ymax
  var view = { cx: (A[0] + A[1]) / 2, cy: (A[2] + A[3]) / 2, scale: 100 };
  var W = 0, Hh = 0, dpr = window.devicePixelRatio || 1;
  var drawn = new Float64Array(2 * n); // canvas CSS-pixel positions drawn at the last draw
  var drawnFrame = -1;
  var trailLen = n > 100 ? 30 : F;

  function fit() {
    var pad = 16;
    view.cx = (A[0] + A[1]) / 2; view.cy = (A[2] + A[3]) / 2;
    view.scale = Math.min((W - 2 * pad) / (A[1] - A[0]), (Hh - 2 * pad) / (A[3] - A[2]));
  }
  function sx(x) { return W / 2 + (x - view.cx) * view.scale; }
  function sy(y) { return Hh / 2 - (y - view.cy) * view.scale; }
  function wx(px) { return view.cx + (px - W / 2) / view.scale; }
  function wy(py) { return view.cy - (py - Hh / 2) / view.scale; }

  function resize(refit) {
    var r = canvas.parentElement.getBoundingClientRect();
    W = Math.max(200, Math.floor(r.width));
    Hh = Math.max(150, Math.round(W * (A[3] - A[2]) / (A[1] - A[0])));
    Hh = Math.min(Hh, Math.max(300, window.innerHeight - 260));
    canvas.width = W * dpr; canvas.height = Hh * dpr;
    canvas.style.width = W + "px"; canvas.style.height = Hh + "px";
    if (refit) fit();
    draw();
  }

  // The density as an image of nx x ny pixels (row 0 at ymin), a white-to-orange ramp.
  var densityImg = (function () {
    var d = D.density, c = document.createElement("canvas");
    c.width = d.nx; c.height = d.ny;
    var g = c.getContext("2d"), img = g.createImageData(d.nx, d.ny), v = bytes(d.values);
    for (var j = 0; j < d.ny; j++) {
      for (var i = 0; i < d.nx; i++) {
        var t = v[j * d.nx + i] / 255, o = ((d.ny - 1 - j) * d.nx + i) * 4;
        img.data[o] = 255; img.data[o + 1] = Math.round(255 - 150 * t);
        img.data[o + 2] = Math.round(255 - 230 * t); img.data[o + 3] = Math.round(200 * t);
      }
    }
    g.putImageData(img, 0, 0);
    return c;
  })();

  function ringPath(flat, ox, oy, q) {
    ctx.moveTo(sx(ox + flat[0] * q), sy(oy + flat[1] * q));
    for (var k = 2; k < flat.length; k += 2) ctx.lineTo(sx(ox + flat[k] * q), sy(oy + flat[k + 1] * q));
    ctx.closePath();
  }

  function cellIndex(f) {
    var fr = D.cells.frames, lo = 0;
    for (var i = 0; i < fr.length; i++) { if (fr[i] <= f) lo = i; else break; }
    return lo;
  }

  function draw() {
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, Hh);
    ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, Hh);
    var x0 = sx(A[0]), x1 = sx(A[1]), y0 = sy(A[3]), y1 = sy(A[2]);
    // terrains, filled lightly, each component outlined
    D.terrains.forEach(function (t, ti) {
      var col = terrainColors[ti];
      t.components.forEach(function (c) {
        ctx.beginPath();
        c.rings.forEach(function (r) { ringPath(r, 0, 0, 1); });
        ctx.globalAlpha = 0.45; ctx.fillStyle = col; ctx.fill("evenodd");
        ctx.globalAlpha = 1; ctx.strokeStyle = col; ctx.lineWidth = 1.5; ctx.stroke();
      });
    });
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(densityImg, x0, y0, x1 - x0, y1 - y0);
    ctx.strokeStyle = "#333"; ctx.lineWidth = 1.5; ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
    // cells of the driving partition (the latest recomputed at or before this frame)
    var ci = cellIndex(frame), cells = D.cells.data[ci];
    var ox = D.cells.origin[0], oy = D.cells.origin[1], q = D.cells.quantum;
    for (var i = 0; i < cells.length; i++) {
      if (!cells[i].length) continue;
      ctx.beginPath();
      cells[i].forEach(function (r) { ringPath(r, ox, oy, q); });
      if (i === selected || i === hover) {
        ctx.globalAlpha = 0.18; ctx.fillStyle = spColor(i); ctx.fill("evenodd");
      }
      ctx.globalAlpha = 0.85; ctx.strokeStyle = spColor(i); ctx.lineWidth = 1.3; ctx.stroke();
      ctx.globalAlpha = 1;
    }
    $("cellsnote").textContent = "cells at step " + D.frames.step[D.cells.frames[ci]];
    // trails
    var f0 = Math.max(0, frame - trailLen);
    ctx.lineWidth = 1.2;
    for (var r = 0; r < n; r++) {
      ctx.beginPath();
      ctx.moveTo(sx(P[(f0 * n + r) * 2]), sy(P[(f0 * n + r) * 2 + 1]));
      for (var f = f0 + 1; f <= frame; f++) ctx.lineTo(sx(P[(f * n + r) * 2]), sy(P[(f * n + r) * 2 + 1]));
      ctx.globalAlpha = 0.6; ctx.strokeStyle = spColor(r); ctx.stroke();
    }
    ctx.globalAlpha = 1;
    // robots
    var rad = n > 200 ? 3 : 6;
    for (var k = 0; k < n; k++) {
      var o = (frame * n + k) * 2, px = sx(P[o]), py = sy(P[o + 1]);
      drawn[2 * k] = px; drawn[2 * k + 1] = py;
      ctx.beginPath(); ctx.arc(px, py, rad, 0, 2 * Math.PI);
      ctx.fillStyle = spColor(k); ctx.fill();
      ctx.lineWidth = (k === selected || k === hover) ? 3 : 1;
      ctx.strokeStyle = (k === selected || k === hover) ? "#000" : "#fff"; ctx.stroke();
      if (TH) {
        var th = TH[frame * n + k];
        ctx.beginPath(); ctx.moveTo(px, py);
        ctx.lineTo(px + 2.2 * rad * Math.cos(th), py - 2.2 * rad * Math.sin(th));
        ctx.lineWidth = 2; ctx.strokeStyle = "#000"; ctx.stroke();
      }
    }
    drawnFrame = frame;
    $("stepnote").textContent = "step " + D.frames.step[frame] + " / " + D.steps +
      "   t = " + D.frames.t[frame].toFixed(3) + " s";
    showInfo();
  }

  function fmt(v, d) { return (v === null || isNaN(v)) ? "n/a" : v.toFixed(d); }

  function showInfo() {
    var i = hover >= 0 ? hover : selected, box = $("info");
    if (i < 0) { box.dataset.robot = ""; box.innerHTML = "<em>Point at or click a robot.</em>"; return; }
    var k = frame * n + i, fl = FL[k], sp = D.species[D.robots.species[i]];
    var last = D.frames.step[frame] >= D.steps;
    var flags = [];
    if (fl & 8) flags.push("speed-limited");
    if (fl & 1) flags.push("barrier/filter active");
    if (fl & 2) flags.push("fallback");
    if (fl & 4) flags.push("corrected");
    box.dataset.robot = String(i);
    box.innerHTML =
      "<b>robot " + i + "</b> <span class='sw' style='background:" + spColor(i) + "'></span><br>" +
      "species: <span id='info-species'>" + sp.name + "</span><br>" +
      "domain: <span id='info-domain'>" + D.robots.domain[i] + "</span><br>" +
      "position: (" + P[2 * k].toFixed(4) + ", " + P[2 * k + 1].toFixed(4) + ")<br>" +
      "h: <span id='info-h'>" + fmt(H[k], 5) + "</span><br>" +
      "|u|: <span id='info-u'>" + (last ? "n/a (last sample)" : fmt(S[k], 5)) + "</span><br>" +
      "filter: <span id='info-flags'>" + (last ? "n/a" : (flags.length ? flags.join(", ") : "nominal")) +
      "</span>";
  }

  function setFrame(f) {
    frame = Math.max(0, Math.min(F - 1, Math.round(f)));
    slider.value = String(frame);
    draw();
    charts.forEach(function (u) { u.redraw(false, false); });
  }

  // playback: 1x plays the run in real time (dt per step)
  var lastTs = null, acc = 0;
  function tick(ts) {
    if (!playing) { lastTs = null; return; }
    if (lastTs !== null) {
      var stepsPerSec = parseFloat(speedSel.value) / (D.dt * Math.max(1, D.frames.stride));
      acc += (ts - lastTs) / 1000 * stepsPerSec;
      if (acc >= 1) {
        var adv = Math.floor(acc); acc -= adv;
        if (frame + adv >= F - 1) { setFrame(F - 1); setPlaying(false); return; }
        setFrame(frame + adv);
      }
    }
    lastTs = ts;
    requestAnimationFrame(tick);
  }
  function setPlaying(p) {
    playing = p; playBtn.textContent = p ? "❚❚ pause" : "▶ play";
    if (p) { if (frame >= F - 1) setFrame(0); acc = 0; requestAnimationFrame(tick); }
  }

  slider.max = String(F - 1);
  slider.addEventListener("input", function () { setFrame(parseInt(slider.value, 10)); });
  playBtn.addEventListener("click", function () { setPlaying(!playing); });
  $("back").addEventListener("click", function () { setFrame(frame - 1); });
  $("fwd").addEventListener("click", function () { setFrame(frame + 1); });
  $("reset").addEventListener("click", function () { fit(); draw(); });

  document.addEventListener("keydown", function (e) {
    if (e.target && e.target.tagName === "SELECT") return;
    var big = e.shiftKey ? 10 : 1, handled = true;
    switch (e.key) {
      case " ": setPlaying(!playing); break;
      case "ArrowRight": case ".": setFrame(frame + big); break;
      case "ArrowLeft": case ",": setFrame(frame - big); break;
      case "Home": setFrame(0); break;
      case "End": setFrame(F - 1); break;
      case "+": case "=": speedSel.selectedIndex = Math.min(speedSel.options.length - 1, speedSel.selectedIndex + 1); break;
      case "-": speedSel.selectedIndex = Math.max(0, speedSel.selectedIndex - 1); break;
      case "0": case "r": fit(); draw(); break;
      case "Escape": selected = -1; draw(); break;
      default: handled = false;
    }
    if (handled) e.preventDefault();
  });

  // zoom (wheel, about the pointer) and pan (drag)
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    var r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top;
    var x = wx(px), y = wy(py), z = Math.exp(-e.deltaY * 0.0015);
    view.scale = Math.max(5, Math.min(1e6, view.scale * z));
    view.cx = x - (px - W / 2) / view.scale; view.cy = y + (py - Hh / 2) / view.scale;
    draw();
  }, { passive: false });
  var drag = null;
  canvas.addEventListener("mousedown", function (e) { drag = { x: e.clientX, y: e.clientY, moved: false }; });
  window.addEventListener("mouseup", function (e) {
    if (drag && !drag.moved) { selected = nearest(e); draw(); }
    drag = null;
  });
  function nearest(e) {
    var r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top;
    var best = -1, bd = 10 * 10;
    for (var i = 0; i < n; i++) {
      var dx = drawn[2 * i] - px, dy = drawn[2 * i + 1] - py, d = dx * dx + dy * dy;
      if (d <= bd) { bd = d; best = i; }
    }
    return best;
  }
  canvas.addEventListener("mousemove", function (e) {
    if (drag) {
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
      if (drag.moved) {
        view.cx -= dx / view.scale; view.cy += dy / view.scale;
        drag.x = e.clientX; drag.y = e.clientY; draw();
      }
      return;
    }
    var h = nearest(e);
    if (h !== hover) { hover = h; draw(); }
  });
  canvas.addEventListener("mouseleave", function () { if (hover >= 0) { hover = -1; draw(); } });

  // legend
  (function () {
    var html = "<div class='lh'>Species</div>";
    D.species.forEach(function (s, i) {
      var count = D.robots.species.filter(function (x) { return x === i; }).length;
      html += "<div><span class='sw' style='background:" + SPECIES_COLORS[i % SPECIES_COLORS.length] +
        "'></span>" + s.name + " (" + count + ") on " + s.terrains.join(", ") + "</div>";
    });
    html += "<div class='lh'>Terrains</div>";
    D.terrains.forEach(function (t, i) {
      html += "<div><span class='sw sq' style='background:" + terrainColors[i] +
        "'></span>" + t.name + " (" + t.components.map(function (c) { return c.name; }).join(", ") + ")</div>";
    });
    html += "<div class='lh'>Density</div><div><span class='ramp'></span> 0 … " +
      D.density.max.toPrecision(3) + "</div>";
    html += "<div class='lh'>Cells</div><div>driving partition: " + D.definition + " (" + D.backend +
      "), recomputed every " + D.cells.every * D.frames.stride + " steps</div>";
    $("legend").innerHTML = html;
  })();

  // charts (uPlot), a cursor at the slider's time
  var charts = [];
  function cursorPlugin() {
    return { hooks: { draw: [function (u) {
      var x = u.valToPos(D.frames.t[frame], "x", true), c = u.ctx;
      c.save(); c.strokeStyle = "#000"; c.lineWidth = 1.5 * dpr; c.setLineDash([4 * dpr, 3 * dpr]);
      c.beginPath(); c.moveTo(x, u.bbox.top); c.lineTo(x, u.bbox.top + u.bbox.height); c.stroke();
      c.restore();
    }] } };
  }
  function chart(el, title, names, series, colors) {
    var w = Math.max(280, Math.floor(el.getBoundingClientRect().width) - 10);
    var opts = {
      title: title, width: w, height: 200, plugins: [cursorPlugin()],
      scales: { x: { time: false } },
      axes: [{ label: "t (s)" }, {}],
      series: [{ label: "t", value: function (u, v) { return v == null ? "" : v.toFixed(3); } }].concat(
        names.map(function (nm, i) {
          // spanGaps: the other cell definition's cost is recorded at some frames only (null
          // at the others); its line joins the samples it has.
          return { label: nm, stroke: colors[i], width: 1.5, spanGaps: true,
            value: function (u, v) { return v == null ? "" : v.toPrecision(5); } };
        })),
    };
    var u = new uPlot(opts, [D.frames.t].concat(series), el);
    u.over.addEventListener("click", function () {
      if (u.cursor.idx != null) setFrame(u.cursor.idx);
    });
    charts.push(u);
  }
  var costNames = Object.keys(D.cost);
  chart($("costchart"), "cost H (" + D.definition + " drives)", costNames,
    costNames.map(function (k) { return D.cost[k]; }), ["#1f77b4", "#d62728", "#2ca02c"]);
  var hNames = Object.keys(D.min_h);
  chart($("hchart"), "smallest barrier value h per species", hNames,
    hNames.map(function (k) { return D.min_h[k]; }),
    hNames.map(function (k) {
      var i = D.species.findIndex(function (s) { return s.name === k; });
      return SPECIES_COLORS[i % SPECIES_COLORS.length];
    }));

  window.addEventListener("resize", function () { resize(true); });
  resize(true);

  // test hook: read back the page's data and what the canvas drew
  window.terracover = {
    data: D,
    frames: F,
    n: n,
    frame: function () { return frame; },
    step: function (f) { return D.frames.step[f]; },
    setFrame: setFrame,
    /** Positions at frame f: from the data, and as drawn (canvas pixels mapped back). */
    positions: function (f) {
      if (f !== undefined && f !== frame) setFrame(f);
      var data = [], shown = [];
      for (var i = 0; i < n; i++) {
        var o = (frame * n + i) * 2;
        data.push([P[o], P[o + 1]]);
        shown.push([wx(drawn[2 * i]), wy(drawn[2 * i + 1])]);
      }
      return { frame: drawnFrame, step: D.frames.step[drawnFrame], data: data, drawn: shown };
    },
    /** Where robot i is drawn, in page coordinates (for pointing at it). */
    robotOnPage: function (i) {
      var r = canvas.getBoundingClientRect();
      return [r.left + drawn[2 * i], r.top + drawn[2 * i + 1]];
    },
    /** Milliseconds from navigation start until the page was drawn and ready. */
    readyMs: performance.now(),
    ready: true,
  };
})();
