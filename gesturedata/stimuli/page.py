"""The self-contained HTML study page of one questionnaire version.

The page needs no server: it opens from the study folder (``file://``), plays the version's
clips in the plan's order from ``clips/`` (WebM, with the MP4 as a second source), asks the
questionnaire's Likert items for every clip (for a pair: for "Robot A" and for "Robot B"),
keeps the answers in the browser's ``localStorage`` after every click (a reload resumes where
the participant was), and at the end downloads a CSV in the long form ``gesturedata stats``
reads::

    participant,system,item,rating,study,version,clip,position

``system`` holds the neutral name of what was rated (``clip-07``, or ``clip-07-A`` /
``clip-07-B`` for a pair); the real systems are only in the hidden manifest, and
``gesturedata study collect`` maps them back (checking ``study`` and ``version``).
The page holds no system name.
"""

from __future__ import annotations

import html
import json
from typing import Any

from gesturedata.stimuli.plan import StudyPlan
from gesturedata.stimuli.questionnaire import Questionnaire

__all__ = ["CSV_HEADER", "page_config", "study_page"]

CSV_HEADER = ("participant", "system", "item", "rating", "study", "version", "clip", "position")
"""Columns of the CSV the page downloads."""


def page_config(
    plan: StudyPlan, questionnaire: Questionnaire, study_id: str, version: int, *, web: bool
) -> dict[str, Any]:
    """What the page of ``version`` (1-based) embeds: no system names, only neutral clip names."""
    clips = []
    for name in plan.versions[version - 1]:
        clip = plan.clip(name)
        sources = ([f"clips/{name}.webm"] if web else []) + [f"clips/{name}.mp4"]
        labels = ["Robot A", "Robot B"] if len(clip.systems) == 2 else [""]
        clips.append({"name": name, "sources": sources, "targets": list(clip.targets()),
                      "labels": labels})  # fmt: skip
    return {
        "study": study_id,
        "version": str(version),
        "header": list(CSV_HEADER),
        "clips": clips,
        **questionnaire.to_dict(),
    }


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1400px;margin:1.5em
auto;padding:0 1em;color:#222;line-height:1.4}
video{max-width:100%;background:#ddd;display:block;margin:.5em auto}
table{border-collapse:collapse;margin:1em auto}th,td{padding:.3em .5em;text-align:center;
border-bottom:1px solid #eee}td.item{text-align:left;max-width:28em}
button{font-size:1.05em;padding:.45em 1.2em;margin:.6em .3em}.note{color:#555}
.hidden{display:none}#progress{color:#555}
"""

_JS = r"""
(function () {
  const CFG = JSON.parse(document.getElementById('study-config').textContent);
  const KEY = 'gesturedata-study:' + CFG.study + ':v' + CFG.version;
  const $ = (id) => document.getElementById(id);
  let state = null;
  try { state = JSON.parse(localStorage.getItem(KEY)); } catch (e) { state = null; }
  if (!state || typeof state !== 'object') state = fresh();
  function fresh() { return {participant: null, index: 0, watched: {}, answers: {}}; }
  function save() { localStorage.setItem(KEY, JSON.stringify(state)); }
  function show(id) {
    for (const s of ['start', 'clip', 'end']) $(s).classList.toggle('hidden', s !== id);
  }
  function newId() {
    const b = new Uint8Array(4); crypto.getRandomValues(b);
    return 'p-' + Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
  }
  function cleanId(text) {
    return (text || '').trim().replace(/[^A-Za-z0-9_.-]/g, '_').slice(0, 64);
  }
  function answered(clip) {
    for (const t of clip.targets) for (const it of CFG.items) {
      if (!state.answers[t] || state.answers[t][it.id] === undefined) return false;
    }
    return true;
  }
  function update() {
    const clip = CFG.clips[state.index];
    const ok = (!CFG.require_full_view || state.watched[clip.name]) && answered(clip);
    $('next').disabled = !ok;
    $('rating').classList.toggle('hidden', CFG.require_full_view && !state.watched[clip.name]);
  }
  function scalePoints() {
    const out = [];
    for (let v = CFG.scale.low; v <= CFG.scale.high; v++) out.push(v);
    return out;
  }
  function renderClip() {
    if (state.index >= CFG.clips.length) { keep(); show('end'); return; }
    const clip = CFG.clips[state.index];
    $('progress').textContent = 'Video ' + (state.index + 1) + ' of ' + CFG.clips.length;
    const video = $('video');
    video.innerHTML = '';
    for (const src of clip.sources) {
      const s = document.createElement('source');
      s.src = src; s.type = src.endsWith('.webm') ? 'video/webm' : 'video/mp4';
      video.appendChild(s);
    }
    video.load();
    const points = scalePoints();
    const table = $('rating');
    table.innerHTML = '';
    const head = document.createElement('tr');
    head.innerHTML = '<th></th>';
    for (let k = 0; k < clip.targets.length; k++) {
      const th = document.createElement('th');
      th.colSpan = points.length; th.textContent = clip.labels[k] || '';
      head.appendChild(th);
    }
    table.appendChild(head);
    const scaleRow = document.createElement('tr');
    scaleRow.innerHTML = '<th></th>';
    for (let k = 0; k < clip.targets.length; k++) for (const v of points) {
      const th = document.createElement('th');
      const label = CFG.scale.labels[v - CFG.scale.low];
      th.textContent = String(v); if (label) th.title = label;
      scaleRow.appendChild(th);
    }
    table.appendChild(scaleRow);
    for (const it of CFG.items) {
      const tr = document.createElement('tr');
      const td = document.createElement('td'); td.className = 'item'; td.textContent = it.text;
      tr.appendChild(td);
      for (const t of clip.targets) for (const v of points) {
        const cell = document.createElement('td');
        const input = document.createElement('input');
        input.type = 'radio'; input.name = t + '|' + it.id; input.value = String(v);
        input.setAttribute('aria-label', it.text + ' ' + v);
        input.checked = !!(state.answers[t] && state.answers[t][it.id] === v);
        input.addEventListener('change', () => {
          state.answers[t] = state.answers[t] || {};
          state.answers[t][it.id] = v; save(); update();
        });
        cell.appendChild(input); tr.appendChild(cell);
      }
      table.appendChild(tr);
    }
    show('clip'); update();
  }
  function markWatched() {
    const clip = CFG.clips[state.index];
    if (clip && !state.watched[clip.name]) { state.watched[clip.name] = true; save(); update(); }
  }
  const video = $('video');
  video.addEventListener('ended', markWatched);
  video.addEventListener('timeupdate', () => {
    if (video.duration && video.currentTime >= video.duration - 0.05) markWatched();
  });
  function field(x) {
    const s = String(x);
    return /[",\r\n]/.test(s) ? '"' + s.replace(/"/g, '""') + '"' : s;
  }
  function csv() {
    const lines = [CFG.header.join(',')];
    CFG.clips.forEach((clip, pos) => {
      for (const t of clip.targets) for (const it of CFG.items) {
        const v = state.answers[t] && state.answers[t][it.id];
        if (v === undefined) continue;
        lines.push([state.participant, t, it.id, v, CFG.study, CFG.version, clip.name, pos + 1]
          .map(field).join(','));
      }
    });
    return lines.join('\n') + '\n';
  }
  function saveBlob(text, name) {
    const blob = new Blob([text], {type: 'text/csv'});
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.appendChild(a); a.click(); a.remove();
  }
  function download() {
    saveBlob(csv(), 'ratings_' + CFG.study + '_v' + CFG.version + '_' + state.participant + '.csv');
    state.downloaded = true; save();
  }
  // every finished participant's rows stay in this browser too, so that nothing is lost when a
  // file was not saved: "all participants" downloads them as one file
  function archive() {
    let done = {};
    try { done = JSON.parse(localStorage.getItem(KEY + ':done')) || {}; } catch (e) { done = {}; }
    return done;
  }
  function keep() {
    const done = archive();
    done[state.participant] = csv().split('\n').slice(1).filter((l) => l).join('\n');
    localStorage.setItem(KEY + ':done', JSON.stringify(done));
  }
  function downloadAll() {
    const rows = Object.values(archive()).filter((r) => r);
    saveBlob([CFG.header.join(',')].concat(rows).join('\n') + '\n',
             'ratings_' + CFG.study + '_v' + CFG.version + '_all.csv');
  }
  $('begin').addEventListener('click', () => {
    state.participant = cleanId($('participant').value) || newId();
    state.index = 0; save(); renderClip();
  });
  $('next').addEventListener('click', () => { state.index += 1; save(); renderClip(); });
  $('download').addEventListener('click', download);
  $('download-all').addEventListener('click', downloadAll);
  $('another').addEventListener('click', () => {
    state = fresh(); save(); $('participant').value = ''; show('start');
  });
  window.gesturedataStudy = {config: CFG, csv: csv, state: () => state};
  if (state.participant) renderClip(); else show('start');
})();
"""


def study_page(config: dict[str, Any]) -> str:
    """The HTML text of a study page embedding ``config`` (:func:`page_config`)."""
    esc = html.escape
    data = json.dumps(config, ensure_ascii=True).replace("</", "<\\/")
    return "\n".join(
        [
            "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
            "<meta name='viewport' content='width=device-width, initial-scale=1'>",
            f"<title>{esc(config['title'])}</title><style>{_CSS}</style></head><body>",
            f"<script type='application/json' id='study-config'>{data}</script>",
            "<section id='start'>",
            f"<h1>{esc(config['title'])}</h1><p>{esc(config['instructions'])}</p>",
            "<p><label>Participant code (leave empty for a random one): "
            "<input id='participant' autocomplete='off'></label></p>",
            "<button id='begin'>Start</button></section>",
            "<section id='clip' class='hidden'><p id='progress'></p>",
            "<video id='video' controls playsinline preload='auto'></video>",
            "<p class='note'>Watch the video to the end; the questions appear below it.</p>",
            "<table id='rating'></table>",
            "<p style='text-align:center'><button id='next' disabled>Next</button></p></section>",
            "<section id='end' class='hidden'><h1>Thank you</h1>",
            "<p>Your answers are stored in this browser. Download them and hand the file to the "
            "experimenter.</p><button id='download'>Download answers (CSV)</button>",
            "<button id='another'>Next participant</button>",
            "<p class='note'>Experimenter: <button id='download-all'>Download all participants "
            "of this version stored in this browser (CSV)</button></p></section>",
            f"<script>{_JS}</script></body></html>",
        ]
    )
