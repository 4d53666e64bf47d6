// step-view: the episode list, its filters and the decision step-through. No libraries, no network.
(function () {
  "use strict";
  var RUN = JSON.parse(document.getElementById("run-data").textContent);
  var SVG = "http://www.w3.org/2000/svg";
  var $ = function (id) { return document.getElementById(id); };
  var state = { episode: null, index: 0 };

  function text(id, value) { $(id).textContent = value == null ? "" : String(value); }
  function pct(v) { return typeof v === "number" ? (100 * v).toFixed(1) : "-"; }

  function summary() {
    var m = RUN.metrics || {};
    var parts = [RUN.episodes.length + " episodes"];
    if (typeof m.sr === "number") {
      var ci = Array.isArray(m.sr_ci95) ? " [" + pct(m.sr_ci95[0]) + ", " + pct(m.sr_ci95[1]) + "]" : "";
      parts.push("SR " + pct(m.sr) + ci);
    }
    if (typeof m.gc === "number") parts.push("GC " + pct(m.gc));
    if (typeof m.plw_sr === "number") parts.push("PLW-SR " + pct(m.plw_sr));
    if (typeof m.spl === "number") parts.push("SPL " + pct(m.spl));
    if (typeof m.errors === "number") parts.push("errors " + m.errors);
    parts.push(RUN.recorded_episodes + " recorded");
    text("run-name", RUN.name);
    text("summary", parts.join(" · "));
    if (RUN.recorded_episodes === 0) {
      $("notice").hidden = false;
      text("notice", "No recordings in this run" + (RUN.record ? "" : " (run.record was false)") +
        ": the list shows what results.jsonl holds. Record decisions with step-run RECIPE run.record=true.");
    }
  }

  function option(select, value) {
    var o = document.createElement("option");
    o.value = value; o.textContent = value; select.appendChild(o);
  }

  function buildList() {
    var body = document.querySelector("#episodes tbody");
    var outcomes = {}, tasks = {};
    RUN.episodes.forEach(function (ep, i) {
      var r = ep.result || {};
      var tr = document.createElement("tr");
      tr.className = "episode";
      tr.dataset.id = ep.episode_id;
      tr.dataset.outcome = ep.outcome;
      tr.dataset.task = ep.task_type;
      tr.dataset.search = [ep.episode_id, ep.task_type, ep.outcome, ep.failure_mode, ep.instruction, ep.scene_id]
        .join(" ").toLowerCase();
      var gc = r.conditions_total ? r.conditions_met + "/" + r.conditions_total : "-";
      [ep.episode_id, ep.task_type, ep.outcome, ep.failure_mode || "", gc, r.steps == null ? "-" : r.steps,
       ep.decisions.length || (r.planner_calls == null ? "-" : r.planner_calls + " (not recorded)")]
        .forEach(function (value, col) {
          var td = document.createElement("td");
          td.textContent = String(value);
          if (col === 2) td.className = "outcome-" + ep.outcome;
          tr.appendChild(td);
        });
      tr.addEventListener("click", function () { select(i, 0); });
      body.appendChild(tr);
      outcomes[ep.outcome] = true;
      if (ep.task_type) tasks[ep.task_type] = true;
    });
    ["success", "fail", "error", "unfinished"].forEach(function (o) { if (outcomes[o]) option($("filter-outcome"), o); });
    Object.keys(tasks).sort().forEach(function (t) { option($("filter-task"), t); });
    ["filter-text", "filter-outcome", "filter-task"].forEach(function (id) {
      $(id).addEventListener("input", applyFilters);
      $(id).addEventListener("change", applyFilters);
    });
    applyFilters();
  }

  function applyFilters() {
    var words = $("filter-text").value.toLowerCase().split(/\s+/).filter(Boolean);
    var outcome = $("filter-outcome").value, task = $("filter-task").value;
    var shown = 0;
    document.querySelectorAll("#episodes tr.episode").forEach(function (tr) {
      var ok = (!outcome || tr.dataset.outcome === outcome) && (!task || tr.dataset.task === task) &&
        words.every(function (w) { return tr.dataset.search.indexOf(w) >= 0; });
      tr.classList.toggle("hidden", !ok);
      if (ok) shown += 1;
    });
    text("shown-count", shown + " of " + RUN.episodes.length + " shown");
  }

  function resultTable(r) {
    var table = $("result-table");
    table.textContent = "";
    Object.keys(r || {}).forEach(function (k) {
      if (k === "error" || k === "extra") return;
      var tr = document.createElement("tr");
      var a = document.createElement("td"), b = document.createElement("td");
      a.textContent = k; b.textContent = JSON.stringify(r[k]);
      tr.appendChild(a); tr.appendChild(b); table.appendChild(tr);
    });
    if (r && r.extra && Object.keys(r.extra).length) {
      var tr = document.createElement("tr");
      var a = document.createElement("td"), b = document.createElement("td");
      a.textContent = "extra"; b.textContent = JSON.stringify(r.extra);
      tr.appendChild(a); tr.appendChild(b); table.appendChild(tr);
    }
    text("error", r && r.error ? r.error : "");
  }

  function select(i, index) {
    state.episode = i;
    var ep = RUN.episodes[i];
    document.querySelectorAll("#episodes tr.episode").forEach(function (tr, j) { tr.classList.toggle("selected", j === i); });
    $("choose").hidden = true;
    $("episode").hidden = false;
    text("episode-title", ep.episode_id + " · " + ep.task_type + " · " + ep.outcome + (ep.failure_mode ? " (" + ep.failure_mode + ")" : ""));
    text("instruction", ep.instruction);
    resultTable(ep.result);
    $("result-box").open = !ep.recorded;
    $("no-recording").hidden = ep.recorded;
    $("steps").hidden = !ep.recorded;
    if (ep.recorded) {
      $("scrub").max = String(ep.decisions.length - 1);
      show(index || 0);
    } else {
      setHash();
    }
  }

  function svgEl(name, attrs, parent) {
    var el = document.createElementNS(SVG, name);
    Object.keys(attrs).forEach(function (k) { el.setAttribute(k, attrs[k]); });
    parent.appendChild(el);
    return el;
  }

  function overlay(id, size) {
    var svg = $(id);
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    if (size) svg.setAttribute("viewBox", "0 0 " + size[0] + " " + size[1]);
    return svg;
  }

  function apply(w2p, x, y) {
    var u = w2p[0][0] * x + w2p[0][1] * y + w2p[0][2];
    var v = w2p[1][0] * x + w2p[1][1] * y + w2p[1][2];
    var h = w2p[2][0] * x + w2p[2][1] * y + w2p[2][2];
    return [u / h, v / h];
  }

  function drawView(d) {
    var size = d.image_sizes.view;
    var svg = overlay("view-overlay", size);
    var chosen = d.decision_record && d.decision_record.kind === "marker" ? d.decision_record.marker_id : null;
    var r = size ? Math.max(6, size[0] / 40) : 8;
    (d.markers || []).forEach(function (m) {
      if (m[0] === chosen) {
        svgEl("circle", { id: "chosen-marker", cx: m[1], cy: m[2], r: r * 1.6, fill: "none", stroke: "#00e5ff", "stroke-width": r / 3 }, svg);
      }
    });
  }

  function drawMap(ep, d) {
    var size = d.image_sizes.map;
    var svg = overlay("map-overlay", size);
    var mp = d.map_pose;
    if (!mp) return;
    var scale = size ? size[1] / 300 : 1;  // by height: a legend may widen the image
    if (mp.world_to_pixel) {
      var pts = [];
      for (var j = 0; j <= state.index; j++) {
        var p = ep.decisions[j].pose;
        if (p) pts.push(apply(mp.world_to_pixel, p.x, p.y).map(function (c) { return c.toFixed(1); }).join(","));
      }
      if (pts.length > 1) {
        svgEl("polyline", { id: "map-path", points: pts.join(" "), fill: "none", stroke: "#ffd400", "stroke-width": 2.5 * scale, "stroke-opacity": 0.9 }, svg);
      }
    }
    if (mp.heading_pixel) {  // an arrow twice as long as the recorded 0.5 m, so it clears the dot
      var hx = mp.pixel[0] + 2 * (mp.heading_pixel[0] - mp.pixel[0]), hy = mp.pixel[1] + 2 * (mp.heading_pixel[1] - mp.pixel[1]);
      svgEl("line", { id: "pose-heading", x1: mp.pixel[0], y1: mp.pixel[1], x2: hx, y2: hy, stroke: "#ff1744", "stroke-width": 3 * scale, "stroke-linecap": "round" }, svg);
    }
    svgEl("circle", { id: "pose-marker", cx: mp.pixel[0], cy: mp.pixel[1], r: 5 * scale, fill: "#ff1744", stroke: "#fff", "stroke-width": 1.5 * scale }, svg);
  }

  function show(index) {
    var ep = RUN.episodes[state.episode];
    if (!ep || !ep.recorded) return;
    index = Math.max(0, Math.min(ep.decisions.length - 1, index));
    state.index = index;
    var d = ep.decisions[index];
    var label = $("decision-index");
    label.dataset.index = String(index);
    label.textContent = "decision " + (index + 1) + " / " + ep.decisions.length;
    text("step-no", "step " + d.step + (d.subgoals ? " · subgoal " + (d.subgoal_index + 1) + " / " + d.subgoals : ""));
    $("scrub").value = String(index);
    $("prev").disabled = index === 0;
    $("next").disabled = index === ep.decisions.length - 1;
    setImage("view", d.images.view);
    setImage("map", d.images.map);
    text("view-caption", d.prompted ? "prompted view with markers" + (d.decision_record && d.decision_record.kind === "marker" ? " (chosen: cyan ring)" : "") : "view (no markers)");
    drawView(d);
    drawMap(ep, d);
    text("subgoal", d.subgoal || "(none)");
    text("feedback", d.feedback ? d.feedback + (d.failure ? " [" + d.failure + "]" : "") : "(previous decision went fine)");
    $("feedback").classList.toggle("failed", !!d.feedback);
    text("reasoning", d.reasoning || d.raw_text || "(none)");
    text("decision", d.decision + (d.parse_failed ? "  (answer unreadable: fallback)" : ""));
    var p = d.pose || {};
    text("pose", "x " + p.x + " m, y " + p.y + " m, heading " + p.heading_deg + "°" + (d.held_object ? " · holding " + d.held_object : ""));
    text("cost", "tokens " + d.tokens_in + " in / " + d.tokens_out + " out" + (d.latency_ms != null ? " · " + d.latency_ms.toFixed(1) + " ms" : ""));
    setHash();
  }

  function setImage(which, src) {  // a decision without that image (no map renderer) hides its figure
    var img = $(which + "-img");
    $(which + "-figure").hidden = !src;
    if (src) img.src = src; else img.removeAttribute("src");
  }

  function setHash() {
    var ep = RUN.episodes[state.episode];
    if (!ep) return;
    var hash = "#" + encodeURIComponent(ep.episode_id) + (ep.recorded ? "/" + state.index : "");
    if (location.hash !== hash) history.replaceState(null, "", hash);
  }

  function fromHash() {
    var m = /^#([^/]*)(?:\/(\d+))?$/.exec(location.hash);
    if (!m) return;
    var id = decodeURIComponent(m[1]);
    for (var i = 0; i < RUN.episodes.length; i++) {
      if (RUN.episodes[i].episode_id === id) { select(i, m[2] ? parseInt(m[2], 10) : 0); return; }
    }
  }

  document.addEventListener("keydown", function (e) {
    var t = e.target;
    if (t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA")) return;
    if (state.episode === null || e.altKey || e.ctrlKey || e.metaKey) return;
    var moves = { ArrowRight: 1, ArrowLeft: -1 };
    if (e.key in moves) { show(state.index + moves[e.key]); e.preventDefault(); }
    else if (e.key === "Home") { show(0); e.preventDefault(); }
    else if (e.key === "End") { show(1e9); e.preventDefault(); }
  });
  $("prev").addEventListener("click", function () { show(state.index - 1); });
  $("next").addEventListener("click", function () { show(state.index + 1); });
  $("scrub").addEventListener("input", function () { show(parseInt($("scrub").value, 10)); });

  summary();
  buildList();
  fromHash();
  window.addEventListener("hashchange", fromHash);  // a link edited or pasted by hand
})();
