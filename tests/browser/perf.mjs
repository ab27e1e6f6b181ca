#!/usr/bin/env node
// Console performance at 100 Hz telemetry: frame rate (requestAnimationFrame intervals), long tasks
// (PerformanceObserver 'longtask', > 50 ms) and JS heap (CDP Performance.getMetrics, with forced GCs)
// over a configurable duration, while the arm runs motions back to back. Prints one JSON object.
//
//   node tests/browser/perf.mjs [--duration 60] [--rate 100] [--no-motion] [--window 20]
// Starts its own telerobotd (like the tests: $TELEROBOTD or build/bin/telerobotd).

import os from 'node:os';
import { start_server, launch_browser, open_console, tid, OPERATOR_TOKEN } from './harness.mjs';

function arg(name, dflt) {
  const i = process.argv.indexOf('--' + name);
  if (i < 0) return dflt;
  const v = process.argv[i + 1];
  return v === undefined || v.startsWith('--') ? true : v;
}

const duration_s = Number(arg('duration', 60));
const rate_hz = Number(arg('rate', 100));
const window_s = String(arg('window', 20));
const with_motion = !process.argv.includes('--no-motion');
const heap_every_s = Math.max(5, Math.min(30, duration_s / 10));

const MOTION = {
  mode: 'high',
  waypoints: [[0.30, 0.0, 0.34], [0.30, 0.05, 0.30], [0.26, 0.0, 0.30], [0.30, -0.05, 0.30], [0.30, 0.0, 0.34]],
  velocity: 0.06,
  allowance: 0.003,
};

const pct = (arr, p) => {
  if (!arr.length) return null;
  const s = [...arr].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))];
};
const mb = (b) => Math.round((b / 1048576) * 100) / 100;

const server = await start_server();
const browser = await launch_browser();
let result;
try {
  const { page, context } = await open_console(browser, server, OPERATOR_TOKEN, { query: `?rate=${rate_hz}` });
  await page.locator(tid('plot-window')).selectOption(window_s);
  const cdp = await context.newCDPSession(page);
  await cdp.send('Performance.enable');
  const heap = async (gc) => {
    if (gc) await cdp.send('HeapProfiler.collectGarbage');
    const { metrics } = await cdp.send('Performance.getMetrics');
    const m = Object.fromEntries(metrics.map((x) => [x.name, x.value]));
    return { used: m.JSHeapUsedSize, total: m.JSHeapTotalSize, nodes: m.Nodes, listeners: m.JSEventListeners,
      task_s: m.TaskDuration, thread_s: m.ThreadTime, process_s: m.ProcessTime, script_s: m.ScriptDuration, layout_s: m.LayoutDuration, style_s: m.RecalcStyleDuration };
  };

  if (with_motion) {
    await page.locator(tid('lock-take')).click();
    await page.locator(`${tid('lock-holder')}[data-mine=true]`).waitFor({ timeout: 5000 });
    await page.locator(tid('import-file')).setInputFiles({ name: 'perf.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(MOTION)) });
  }
  // Warm up: fill the plot window before measuring.
  await page.waitForTimeout(3000);
  const heap_start = await heap(true);

  await page.evaluate(() => {
    const p = (window.__perf = { frames: [], long: [], long_at: [], loaf: [], last: performance.now(), t0: performance.now(), msgs0: window.telerobot.stream.messages, samples0: window.telerobot.telemetry.samples });
    new PerformanceObserver((list) => { for (const e of list.getEntries()) { p.long.push(e.duration); p.long_at.push(Math.round((e.startTime - p.t0) / 100) / 10); } }).observe({ type: 'longtask' });
    // Long animation frames (script + style + layout + paint of one frame over 50 ms), where supported.
    try { new PerformanceObserver((list) => { for (const e of list.getEntries()) { p.loaf.push(e.duration); if (e.duration > 40) (p.loaf_detail ||= []).push({ at_s: Math.round((e.startTime - p.t0) / 100) / 10, ms: Math.round(e.duration), blocking_ms: Math.round(e.blockingDuration || 0), render_ms: Math.round(e.renderStart ? e.startTime + e.duration - e.renderStart : 0), style_layout_ms: Math.round(e.styleAndLayoutStart ? e.startTime + e.duration - e.styleAndLayoutStart : 0), scripts: (e.scripts || []).map((s) => ({ ms: Math.round(s.duration), invoker: s.invoker, src: (s.sourceURL || '').split('/').pop() + ':' + s.sourceCharPosition, fn: s.sourceFunctionName, layout_ms: Math.round(s.forcedStyleAndLayoutDuration || 0) })) }); } }).observe({ type: 'long-animation-frame' }); } catch { /* older Chromium */ }
    // Layout changes that resize the plots or the 3D view (each costs uPlot/WebGL a full rebuild).
    p.resizes = [];
    const ro = new ResizeObserver((es) => { for (const e of es) p.resizes.push({ at_s: Math.round((performance.now() - p.t0) / 100) / 10, el: e.target.dataset.testid, w: Math.round(e.contentRect.width), h: Math.round(e.contentRect.height) }); });
    for (const id of ['plot-joints', 'view-3d']) ro.observe(document.querySelector(`[data-testid="${id}"]`));
    const tick = (t) => { p.frames.push(t - p.last); p.last = t; if (!p.stop) requestAnimationFrame(tick); };
    requestAnimationFrame(tick);
  });

  const heap_series = [];
  const t_end = Date.now() + duration_s * 1000;
  let next_heap = Date.now() + heap_every_s * 1000;
  let motions = 0;
  while (Date.now() < t_end) {
    if (with_motion) {
      const ctl = await page.locator(tid('controller-state')).getAttribute('data-state');
      if (ctl === 'idle' || ctl === 'holding') {
        await page.locator(tid('execute-button')).click();
        motions++;
      }
    }
    if (Date.now() >= next_heap) {
      const h = await heap(false);
      heap_series.push({ t_s: Math.round(duration_s - (t_end - Date.now()) / 1000), used_mb: mb(h.used) });
      next_heap += heap_every_s * 1000;
    }
    await page.waitForTimeout(250);
  }

  const p = await page.evaluate(() => {
    const p = window.__perf;
    p.stop = true;
    const el = (performance.now() - p.t0) / 1000;
    return { frames: p.frames.slice(1), long: p.long, long_at: p.long_at, loaf: p.loaf, loaf_detail: p.loaf_detail || [], resizes: p.resizes.slice(0, 50), scroll: [document.documentElement.scrollHeight, innerHeight, document.documentElement.clientWidth], elapsed_s: el,
      msgs: window.telerobot.stream.messages - p.msgs0, samples: window.telerobot.telemetry.samples - p.samples0,
      dropped: window.telerobot.dropped, gaps: window.telerobot.gaps };
  });
  const heap_end = await heap(true);
  const frames = p.frames;
  result = {
    duration_s: Math.round(p.elapsed_s * 10) / 10,
    telemetry: { requested_rate_hz: rate_hz, messages_per_s: Math.round((p.msgs / p.elapsed_s) * 10) / 10,
      samples_per_s: Math.round(p.samples / p.elapsed_s), dropped: p.dropped, seq_gaps: p.gaps },
    motions_started: motions,
    frames: {
      count: frames.length,
      fps_mean: Math.round((frames.length / p.elapsed_s) * 10) / 10,
      interval_ms_p50: pct(frames, 50), interval_ms_p95: pct(frames, 95), interval_ms_p99: pct(frames, 99),
      interval_ms_max: frames.length ? Math.max(...frames) : null,
      over_50ms: frames.filter((f) => f > 50).length,
    },
    long_tasks: { at_s: p.long_at, count: p.long.length, max_ms: p.long.length ? Math.max(...p.long) : 0, total_ms: p.long.reduce((a, b) => a + b, 0) },
    long_animation_frames: { count: p.loaf.length, max_ms: p.loaf.length ? Math.max(...p.loaf) : 0, over_40ms: p.loaf_detail },
    main_thread_busy: {
      // Fractions of wall time the renderer's main thread spent on tasks, script, layout, style.
      task: Math.round(((heap_end.task_s - heap_start.task_s) / p.elapsed_s) * 1000) / 1000,
      // CPU actually given to the main thread and to the whole renderer process: when `task` (wall
      // time inside tasks) is well above `thread_cpu`, the tasks were waiting for a core, not working.
      thread_cpu: Math.round(((heap_end.thread_s - heap_start.thread_s) / p.elapsed_s) * 1000) / 1000,
      renderer_process_cpu: Math.round(((heap_end.process_s - heap_start.process_s) / p.elapsed_s) * 1000) / 1000,
      script: Math.round(((heap_end.script_s - heap_start.script_s) / p.elapsed_s) * 1000) / 1000,
      layout: Math.round(((heap_end.layout_s - heap_start.layout_s) / p.elapsed_s) * 1000) / 1000,
      style: Math.round(((heap_end.style_s - heap_start.style_s) / p.elapsed_s) * 1000) / 1000,
    },
    cpu_load_average: os.loadavg().map((v) => Math.round(v * 100) / 100),
    heap_mb: {
      after_gc_start: mb(heap_start.used), after_gc_end: mb(heap_end.used),
      growth_after_gc: mb(heap_end.used - heap_start.used),
      max_sampled: heap_series.length ? Math.max(...heap_series.map((h) => h.used_mb)) : null,
      series: heap_series,
    },
    layout: { resizes: p.resizes, page_scroll_height_viewport_client_width: p.scroll },
    dom_nodes: { start: heap_start.nodes, end: heap_end.nodes },
    event_listeners: { start: heap_start.listeners, end: heap_end.listeners },
    how: 'headless Chromium (Debian), software rendering; fps from rAF intervals, long tasks from PerformanceObserver(longtask), heap from CDP Performance.getMetrics after HeapProfiler.collectGarbage',
  };
} finally {
  await browser.close();
  await server.stop();
}
for (const k of ['interval_ms_p50', 'interval_ms_p95', 'interval_ms_p99', 'interval_ms_max']) {
  if (result.frames[k] !== null) result.frames[k] = Math.round(result.frames[k] * 100) / 100;
}
console.log(JSON.stringify(result, null, 2));
