"""The report page's own style sheet and script (Plotly's bundle is embedded beside them, from its wheel).

The script draws every figure from the JSON embedded in the page, then drives each animation with its own
``requestAnimationFrame`` loop: a frame is shown by ``Plotly.animate(gd, [name], {mode: "immediate", frame:
{duration: 0, redraw: false}, transition: {duration: 0}})`` (``redraw: true`` when the figure's
``layout.meta.redraw`` asks for it: 3-D scenes), never awaited, so playback runs at the speed
chosen whatever Plotly's transitions cost. The page records its state for tests and tools:
``document.body.dataset.ready`` is ``"true"`` once every figure is drawn (``"error"`` if one failed), and
each animation's container carries ``data-frame``, the index of the frame shown.
"""

from __future__ import annotations

__all__ = ["SCRIPT", "STYLE"]

STYLE = """
:root { --fg: #1d2330; --muted: #5b6475; --line: #d9dde5; --bad: #b42318; --good: #067647; --warn: #b54708; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--fg);
       background: #f6f7f9; }
header { background: #1d2330; color: #fff; padding: 14px 28px; }
header h1 { margin: 0; font-size: 22px; font-weight: 600; }
header p { margin: 4px 0 0; color: #c9cfdb; font-size: 13px; }
nav { background: #fff; border-bottom: 1px solid var(--line); padding: 6px 28px; font-size: 13px;
      position: sticky; top: 0; z-index: 10; }
nav a { color: #1f4fa3; margin-right: 14px; text-decoration: none; }
main { max-width: 1320px; margin: 0 auto; padding: 10px 28px 40px; }
section { background: #fff; border: 1px solid var(--line); border-radius: 6px; margin: 16px 0; padding: 12px 18px; }
section h2 { margin: 4px 0 8px; font-size: 18px; }
section h3 { margin: 14px 0 6px; font-size: 15px; }
.lead { color: var(--muted); margin: 0 0 8px; }
.headline { margin: 6px 0; padding-left: 20px; }
.headline li { margin: 3px 0; }
.bad, li.bad b { color: var(--bad); }
.good, li.good b { color: var(--good); }
.warn { color: var(--warn); }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-size: 13px; margin: 6px 0 10px; }
th, td { border-bottom: 1px solid var(--line); padding: 3px 10px; text-align: left; vertical-align: top; }
th { background: #f0f2f5; font-weight: 600; }
table.metrics td:nth-child(n+3) { text-align: right; font-variant-numeric: tabular-nums; }
.matrix { font-family: ui-monospace, monospace; font-size: 12px; }
pre { background: #f6f7f9; padding: 8px; overflow-x: auto; font-size: 12px; max-height: 420px; }
.grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(560px, 1fr)); gap: 10px; }
.plot { min-height: 200px; }
.controls { display: flex; align-items: center; gap: 12px; margin: 4px 0 6px; font-size: 14px; }
.controls button { font-size: 14px; padding: 4px 14px; min-width: 84px; cursor: pointer; }
.controls input[type=range] { flex: 1; }
.controls .sh-time { font-variant-numeric: tabular-nums; min-width: 90px; }
.note { color: var(--muted); font-size: 13px; }
"""

SCRIPT = r"""
(function () {
  "use strict";
  var CONFIG = {displaylogo: false, responsive: true, modeBarButtonsToRemove: ["sendDataToCloud"]};

  function readJSON(id) { return JSON.parse(document.getElementById(id).textContent); }

  function setupAnimation(gd, box) {
    var times = gd.layout.meta.times, n = times.length, redraw = !!gd.layout.meta.redraw;
    var play = box.querySelector(".sh-play"), slider = box.querySelector(".sh-slider");
    var label = box.querySelector(".sh-time"), speed = box.querySelector(".sh-speed");
    var current = 0, playing = false, startClock = null, startTime = 0;
    slider.max = String(n - 1);
    function show(i) {
      current = i;
      slider.value = String(i);
      label.textContent = "t = " + times[i].toFixed(2) + " s";
      box.dataset.frame = String(i);
      Plotly.animate(gd, [String(i)], {mode: "immediate", frame: {duration: 0, redraw: redraw},
                                       transition: {duration: 0}});
    }
    function stop() { playing = false; play.textContent = "\u25B6 Play"; box.dataset.playing = "false"; }
    function tick(now) {
      if (!playing) { return; }
      if (startClock === null) { startClock = now; startTime = times[current]; }
      var t = startTime + (now - startClock) / 1000 * parseFloat(speed.value);
      var i = current;
      while (i < n - 1 && times[i + 1] <= t) { i++; }
      if (i !== current) { show(i); }
      if (i >= n - 1) { stop(); return; }
      requestAnimationFrame(tick);
    }
    play.addEventListener("click", function () {
      if (playing) { stop(); return; }
      if (current >= n - 1) { show(0); }
      playing = true; startClock = null; play.textContent = "\u275A\u275A Pause"; box.dataset.playing = "true";
      requestAnimationFrame(tick);
    });
    slider.addEventListener("input", function () { stop(); show(parseInt(slider.value, 10)); });
    speed.addEventListener("change", function () { startClock = null; });
    box.dataset.frame = "0";
    label.textContent = "t = " + times[0].toFixed(2) + " s";
  }

  function draw() {
    var specs = readJSON("sh-figure-list");
    var jobs = specs.map(function (id) {
      var fig = readJSON(id + "-json"), gd = document.getElementById(id);
      return Plotly.newPlot(gd, fig.data, fig.layout, CONFIG).then(function () {
        if (fig.frames && fig.frames.length) {
          return Plotly.addFrames(gd, fig.frames).then(function () {
            setupAnimation(gd, gd.closest(".sh-animation"));
          });
        }
      });
    });
    Promise.all(jobs).then(function () { document.body.dataset.ready = "true"; },
                           function (err) { document.body.dataset.ready = "error"; console.error(err); });
  }

  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", draw); } else { draw(); }
})();
"""
