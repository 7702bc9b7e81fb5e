// The one page of the dashboard: no external resource, so it works offline.
// It long-polls /api/state?since=VERSION and redraws; nothing on it writes.
#include "workers/cli/dashboard/dashboard.h"

namespace tom::workers {

const char* dashboard_page() {
  return R"HTML(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>tomsweep dashboard</title>
<link rel="icon" href="data:,">
<style>
body { font: 14px/1.4 system-ui, sans-serif; margin: 1em 2em; color: #222; background: #fff; }
h1 { font-size: 1.4em; margin: 0 0 .3em; }
h2 { font-size: 1.1em; margin: 1.2em 0 .4em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; }
th, td { padding: 2px 8px; text-align: left; border-bottom: 1px solid #eee; white-space: nowrap; }
th.sortable { cursor: pointer; user-select: none; }
th.sortable:hover { background: #f3f3f3; }
.bar { display: inline-block; width: 320px; height: 14px; background: #eee; vertical-align: middle; }
.bar > div { height: 100%; background: #3a7; }
.muted { color: #888; }
.state-done { color: #3a7; } .state-failed, .state-lost { color: #c33; font-weight: bold; }
.state-running { color: #27c; } .state-stopped { color: #888; }
#curves { border: 1px solid #ddd; background: #fcfcfc; }
#js-errors { color: #c33; }
.tables table { margin-bottom: 1em; } .tables td, .tables th { border: 1px solid #ddd; }
</style>
</head>
<body>
<h1>tomsweep dashboard <span id="conn" class="muted">connecting...</span></h1>
<div id="js-errors"></div>
<div id="campaigns"><p class="muted">no campaign seen yet</p></div>

<h2>Workers</h2>
<table id="workers"><thead><tr><th>worker</th><th>state</th><th>host</th><th>slots free</th>
<th>roles</th><th>running jobs</th><th>version</th></tr></thead><tbody></tbody></table>

<h2>Jobs <input id="filter" placeholder="filter: text in any column" size="32"></h2>
<table id="jobs"><thead><tr>
<th class="sortable" data-key="job_id">job</th><th class="sortable" data-key="kind">kind</th>
<th class="sortable" data-key="point">grid point</th><th class="sortable" data-key="state">state</th>
<th class="sortable" data-key="worker_id">worker</th><th class="sortable" data-key="attempt">attempt</th>
<th class="sortable" data-key="epoch">epoch</th><th class="sortable" data-key="accuracy">val acc</th>
<th>status</th></tr></thead><tbody></tbody></table>
<p id="jobs-shown" class="muted"></p>

<h2>Failures</h2>
<ul id="failures"><li class="muted">none</li></ul>

<h2>Learning curves (validation target accuracy by epoch)</h2>
<svg id="curves" width="760" height="300" viewBox="0 0 760 300" role="img" aria-label="learning curves"></svg>
<div id="curve-legend" class="muted"></div>

<h2>Significance tables (as results arrive)</h2>
<p id="tables-note" class="muted"></p>
<div id="tables" class="tables"></div>
<p id="report"></p>

<h2>Changes seen</h2>
<ol id="changes"></ol>

<p class="muted">Read-only view fed from DDS domain <span id="domain">?</span>.
JSON for scripts: <a href="/api/state">/api/state</a>.</p>

<script>
"use strict";
var version = 0;
// The page's own ?wait=MS is passed on to /api/state (see docs/topics.md).
var waitParam = (function () {
  var m = /[?&]wait=([0-9]+)/.exec(window.location.search);
  return m ? "&wait=" + m[1] : "";
})();
var last = null;
var sortKey = "job_id", sortUp = true;
var prevState = {};
var palette = ["#27c", "#c52", "#3a7", "#a3c", "#c93", "#2aa", "#777", "#e6a", "#58c", "#9b3"];

window.onerror = function (msg) {
  document.getElementById("js-errors").textContent = "script error: " + msg;
};

function el(tag, text, cls) {
  var e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = String(text);
  if (cls) e.className = cls;
  return e;
}
function pct(v) { return (v === null || v === undefined) ? "-" : (100 * v).toFixed(1) + "%"; }
function dur(s) {
  if (s === null || s === undefined || s < 0) return "?";
  s = Math.round(s);
  var h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), r = s % 60;
  return (h ? h + "h " : "") + (h || m ? m + "m " : "") + r + "s";
}
function row(cells, cls) {
  var tr = el("tr");
  cells.forEach(function (c, i) {
    var td = el("td", c);
    if (cls && cls[i]) td.className = cls[i];
    tr.appendChild(td);
  });
  return tr;
}

function drawCampaigns(s) {
  var box = document.getElementById("campaigns");
  box.textContent = "";
  if (!s.campaigns.length) { box.appendChild(el("p", "no campaign seen yet", "muted")); return; }
  s.campaigns.forEach(function (c) {
    var d = el("div");
    d.className = "campaign";
    d.dataset.id = c.campaign_id;
    var h = el("h2", "campaign " + c.name + " (" + c.campaign_id + ") ");
    h.appendChild(el("span", c.state, "state-" + c.state));
    d.appendChild(h);
    var share = c.jobs_total ? c.jobs_done / c.jobs_total : 0;
    var bar = el("span", null, "bar");
    var fill = el("div");
    fill.style.width = (100 * share).toFixed(1) + "%";
    bar.appendChild(fill);
    d.appendChild(bar);
    var p = el("span", " ");
    [["done", c.jobs_done], ["total", c.jobs_total], ["running", c.jobs_running],
     ["assigned", c.jobs_assigned], ["pending", c.jobs_pending], ["failed", c.jobs_failed]]
      .forEach(function (kv, i) {
        if (i) p.appendChild(document.createTextNode(i === 1 ? " / " : ", "));
        var n = el("span", kv[1]);
        n.className = "count-" + kv[0];
        p.appendChild(n);
        if (i) p.appendChild(document.createTextNode(" " + kv[0]));
      });
    d.appendChild(p);
    var eta = c.state === "running" ? "ETA " + dur(c.eta_seconds) : "finished";
    var started = c.started_unix_ms ? new Date(c.started_unix_ms).toISOString().replace("T", " ").slice(0, 19) + "Z" : "?";
    d.appendChild(el("p", eta + " - started " + started + " - coordinator " + c.coordinator +
                     (c.results_duplicate ? " - " + c.results_duplicate + " duplicate result(s)" : "") +
                     (c.results_rejected ? " - " + c.results_rejected + " rejected" : ""), "muted"));
    box.appendChild(d);
  });
}

function drawWorkers(s) {
  var tb = document.querySelector("#workers tbody");
  tb.textContent = "";
  s.workers.forEach(function (w) {
    tb.appendChild(row([w.worker_id, w.state, w.host, w.free_slots + "/" + w.total_slots,
                        w.roles.join(","), w.running_job_ids.length, w.version],
                       [null, "state-" + w.state]));
  });
}

function status(j) {
  if (j.state === "running" || j.state === "assigned") {
    if (j.total_epochs) return j.message + " epoch " + j.epoch + "/" + j.total_epochs + ", ETA " + dur(j.eta_seconds);
    if (j.total_steps) return j.message + " " + j.step + "/" + j.total_steps;
    return j.message;
  }
  return "";
}

function drawJobs(s) {
  var f = document.getElementById("filter").value.toLowerCase();
  var jobs = s.jobs.filter(function (j) {
    if (!f) return true;
    return [j.job_id, j.kind, j.point, j.state, j.worker_id, status(j)].join(" ").toLowerCase().indexOf(f) >= 0;
  });
  jobs.sort(function (a, b) {
    var x = a[sortKey], y = b[sortKey];
    if (x === null) x = -1;
    if (y === null) y = -1;
    var r = x < y ? -1 : x > y ? 1 : 0;
    return sortUp ? r : -r;
  });
  var tb = document.querySelector("#jobs tbody");
  tb.textContent = "";
  jobs.forEach(function (j) {
    var tr = row([j.job_id, j.kind, j.point, j.state, j.worker_id, j.attempt,
                  j.total_epochs ? j.epoch + "/" + j.total_epochs : "-",
                  j.kind === "train" ? pct(j.accuracy) : "-", status(j)],
                 [null, null, null, "state-" + j.state]);
    tr.dataset.job = j.job_id;
    tr.dataset.state = j.state;
    tb.appendChild(tr);
  });
  document.getElementById("jobs-shown").textContent = jobs.length + " of " + s.jobs.length + " job(s) shown";
}

function drawFailures(s) {
  var ul = document.getElementById("failures");
  ul.textContent = "";
  if (!s.failures.length) { ul.appendChild(el("li", "none", "muted")); return; }
  s.failures.forEach(function (r) {
    ul.appendChild(el("li", r.job_id + " attempt " + r.attempt + " on " + r.worker_id + ": " + r.error));
  });
}

function drawCurves(s) {
  var svg = document.getElementById("curves");
  var ns = "http://www.w3.org/2000/svg";
  while (svg.firstChild) svg.removeChild(svg.firstChild);
  var W = 760, H = 300, L = 50, R = 10, T = 10, B = 30;
  var maxE = 1;
  s.curves.forEach(function (c) { c.points.forEach(function (p) { if (p[0] > maxE) maxE = p[0]; }); });
  function X(e) { return L + (W - L - R) * (maxE > 1 ? (e - 1) / (maxE - 1) : 0.5); }
  function Y(a) { return T + (H - T - B) * (1 - a); }
  function line(x1, y1, x2, y2, color) {
    var l = document.createElementNS(ns, "line");
    l.setAttribute("x1", x1); l.setAttribute("y1", y1); l.setAttribute("x2", x2); l.setAttribute("y2", y2);
    l.setAttribute("stroke", color);
    svg.appendChild(l);
  }
  function text(x, y, t, anchor) {
    var e = document.createElementNS(ns, "text");
    e.setAttribute("x", x); e.setAttribute("y", y); e.setAttribute("font-size", "11");
    e.setAttribute("text-anchor", anchor || "middle");
    e.textContent = t;
    svg.appendChild(e);
  }
  for (var a = 0; a <= 1.0001; a += 0.25) {
    line(L, Y(a), W - R, Y(a), "#eee");
    text(L - 4, Y(a) + 4, (100 * a).toFixed(0) + "%", "end");
  }
  for (var e = 1; e <= maxE; e++) text(X(e), H - B + 16, String(e));
  line(L, T, L, H - B, "#999");
  line(L, H - B, W - R, H - B, "#999");
  var legend = document.getElementById("curve-legend");
  legend.textContent = s.curves.length ? "" : "no trainer has finished an epoch yet";
  s.curves.forEach(function (c, i) {
    var color = palette[i % palette.length];
    var pts = c.points.map(function (p) { return X(p[0]).toFixed(1) + "," + Y(p[1]).toFixed(1); }).join(" ");
    var pl = document.createElementNS(ns, "polyline");
    pl.setAttribute("points", pts);
    pl.setAttribute("fill", "none");
    pl.setAttribute("stroke", color);
    pl.setAttribute("stroke-width", c.running ? "2.5" : "1.2");
    pl.setAttribute("data-job", c.job_id);
    svg.appendChild(pl);
    c.points.forEach(function (p) {
      var dot = document.createElementNS(ns, "circle");
      dot.setAttribute("cx", X(p[0])); dot.setAttribute("cy", Y(p[1])); dot.setAttribute("r", "2.5");
      dot.setAttribute("fill", color);
      svg.appendChild(dot);
    });
    var item = el("span", "\u25A0 " + c.label + (c.running ? " (running)" : "") + "   ");
    item.style.color = color;
    legend.appendChild(item);
  });
}

function drawTables(s) {
  document.getElementById("tables-note").textContent = s.tables_note;
  var t = document.getElementById("tables");
  if (t.dataset.html !== s.tables_html) {
    t.innerHTML = s.tables_html;  // rendered by tomsweep (coordinator/tables), escaped there
    t.dataset.html = s.tables_html;
  }
  var r = document.getElementById("report");
  r.textContent = "";
  if (s.report) {
    var a = el("a", "final report");
    a.href = s.report;
    r.appendChild(a);
  } else {
    r.appendChild(el("span", "final report: tomsweep report --db LEDGER --out DIR (or start the dashboard with --report DIR)", "muted"));
  }
}

function noteChanges(s) {
  var ol = document.getElementById("changes");
  var stamp = new Date(s.now_unix_ms).toISOString().slice(11, 19);
  s.jobs.forEach(function (j) {
    var before = prevState[j.job_id];
    if (before !== undefined && before !== j.state) {
      var li = el("li", stamp + " job " + j.job_id + " (" + j.point + "): " + before + " -> " + j.state);
      li.className = "change change-" + j.state;
      ol.insertBefore(li, ol.firstChild);
      while (ol.children.length > 200) ol.removeChild(ol.lastChild);
    }
    prevState[j.job_id] = j.state;
  });
}

function draw(s) {
  last = s;
  document.getElementById("domain").textContent = s.domain;
  drawCampaigns(s);
  drawWorkers(s);
  drawJobs(s);
  drawFailures(s);
  drawCurves(s);
  drawTables(s);
  noteChanges(s);
  document.body.dataset.version = s.version;
}

function poll() {
  fetch("/api/state?since=" + version + waitParam, {cache: "no-store"})
    .then(function (r) { if (!r.ok) throw new Error("HTTP " + r.status); return r.json(); })
    .then(function (s) {
      document.getElementById("conn").textContent = "live";
      if (s.version !== version) { version = s.version; draw(s); }
      setTimeout(poll, 250);
    })
    .catch(function () {
      document.getElementById("conn").textContent = "connection lost, retrying...";
      setTimeout(poll, 2000);
    });
}

document.getElementById("filter").addEventListener("input", function () { if (last) drawJobs(last); });
Array.prototype.forEach.call(document.querySelectorAll("th.sortable"), function (th) {
  th.addEventListener("click", function () {
    var k = th.dataset.key;
    if (k === sortKey) sortUp = !sortUp; else { sortKey = k; sortUp = true; }
    if (last) drawJobs(last);
  });
});
poll();
</script>
</body>
</html>
)HTML";
}

}  // namespace tom::workers
