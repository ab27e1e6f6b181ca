// Motion history: the server's motion list with each motion's summary, its CSV record, and
// opening a record into the plots and the 3D view. Jog sessions (source "live") come in runs of
// many short motions: consecutive ones fold into one group row, so they do not bury planned runs.

const FINAL = new Set(['done', 'stopped', 'failed']);
const MAX_ROWS = 50;          // rows and groups shown
const MAX_MOTIONS = 400;      // newest motions considered
const COLUMNS = ['id', 'mode', 'status', 'time (s)', 'moved (m)', 'max err (µm)', 'rms err (µm)', 'increments'];

function cell(text, label) { const td = document.createElement('td'); td.textContent = text; td.dataset.label = label; return td; }
function f(v, scale = 1, digits = 3) { return typeof v === 'number' && Number.isFinite(v) ? (v * scale).toFixed(digits) : '–'; }
function sum(list, fn) { return list.reduce((a, m) => a + (Number(fn(m)) || 0), 0); }

/** Parses the record CSV into columns by header name. */
export function parse_csv(text) {
  const lines = text.split(/\r?\n/).filter((l) => l.length > 0);
  if (lines.length < 1) throw new Error('The record is empty.');
  const header = lines[0].split(',').map((h) => h.trim());
  const cols = {};
  header.forEach((h) => { cols[h] = new Float64Array(lines.length - 1); });
  for (let r = 1; r < lines.length; r++) {
    const cells = lines[r].split(',');
    for (let c = 0; c < header.length; c++) cols[header[c]][r - 1] = Number(cells[c]);
  }
  return { header, cols, rows: lines.length - 1 };
}

/** Items to show, newest first: motions, and runs of consecutive jog sessions as groups. */
export function group_motions(motions, filter) {
  const items = [];
  for (const m of motions) {
    const live = m.source === 'live';
    if (filter === 'request' && live) continue;
    if (filter === 'live' && !live) continue;
    const last = items[items.length - 1];
    if (live && filter === 'all') {
      if (last?.group) last.motions.push(m);
      else items.push({ group: true, motions: [m] });
    } else items.push({ group: false, key: m.id, motion: m });
  }
  // A group is named by its oldest session: new sessions join it at the top, its name stays.
  for (const it of items) if (it.group) it.key = 'g-' + it.motions[it.motions.length - 1].id;
  return items.slice(0, MAX_ROWS);
}

export class History {
  constructor({ api, tbody, on_error, on_open, err_el, filter_el }) {
    this.api = api;
    this.tbody = tbody;
    this.on_error = on_error;
    this.on_open = on_open;
    this.err_el = err_el;
    this.filter_el = filter_el;
    this.details = new Map(); // id -> motion object with summary (only final ones are cached)
    this.open_groups = new Set();
    this.rows = new Map();    // key -> {tr, sig}
    this.busy = false;
    this.again = false;
    this.last = [];
    filter_el?.addEventListener('change', () => this.render(this.last));
  }

  async refresh() {
    if (this.busy) { this.again = true; return; }
    this.busy = true;
    try {
      const list = (await this.api.motions()).motions ?? [];
      const recent = list.slice(-MAX_MOTIONS).reverse();
      // The list carries summaries; ask for one motion only where it does not.
      await Promise.all(recent.map(async (m) => {
        if (m.summary || !FINAL.has(m.status ?? '')) { this.details.set(m.id, m); return; }
        const cached = this.details.get(m.id);
        if (cached?.summary) return;
        try { this.details.set(m.id, await this.api.motion(m.id)); } catch { this.details.set(m.id, m); }
      }));
      const keep = new Set(recent.map((m) => m.id));
      for (const id of this.details.keys()) if (!keep.has(id)) this.details.delete(id); // bounded
      this.last = recent.map((m) => ({ ...m, ...(this.details.get(m.id) ?? {}) }));
      this.render(this.last);
      this.err_el.textContent = '';
    } catch (e) {
      this.on_error(this.err_el, 'Motion history', e);
    } finally {
      this.busy = false;
      if (this.again) { this.again = false; this.refresh(); }
    }
  }

  /** Updates the table in place: rows are kept by key, and only a row whose figures changed is
   *  rewritten, so a refresh after each motion touches one or two rows, not the whole table. */
  render(motions) {
    const filter = this.filter_el?.value ?? 'all';
    const want = [];
    const keep = new Set();
    const use = (key, make, fill, sig) => {
      let row = this.rows.get(key);
      if (!row) { row = { tr: make(), sig: null }; this.rows.set(key, row); }
      if (row.sig !== sig) { fill(row.tr); row.sig = sig; }
      keep.add(key);
      want.push(row.tr);
      return row;
    };
    for (const item of group_motions(motions, filter)) {
      if (!item.group) {
        const m = item.motion, s = m.summary ?? {};
        use(m.id, () => this.make_row(m.id), (tr) => this.fill_row(tr, m, s), JSON.stringify([m.mode, m.status, m.message, m.source, s]));
        continue;
      }
      const open = this.open_groups.has(item.key);
      const ids = item.motions.map((m) => m.id);
      use(item.key, () => this.make_group(item.key), (tr) => this.fill_group(tr, item, open),
        JSON.stringify([ids, open, item.motions.map((m) => [m.status, m.summary?.distance_m])]));
      if (!open) continue;
      for (const m of item.motions) {
        const s = m.summary ?? {};
        const row = use(m.id, () => this.make_row(m.id), (tr) => this.fill_row(tr, m, s), JSON.stringify([m.mode, m.status, m.message, m.source, s]));
        row.tr.classList.add('in-group');
      }
    }
    for (const [key, row] of this.rows) if (!keep.has(key)) { row.tr.remove(); this.rows.delete(key); }
    // Put the rows in order, moving only those that are out of place (usually: one new row at the top).
    let at = this.tbody.firstElementChild;
    for (const tr of want) {
      if (tr === at) { at = at.nextElementSibling; continue; }
      this.tbody.insertBefore(tr, at);
    }
    while (at) { const next = at.nextElementSibling; at.remove(); at = next; }
  }

  make_group(key) {
    const tr = document.createElement('tr');
    tr.className = 'group';
    tr.dataset.testid = 'jog-group';
    tr.dataset.group = key;
    const td = document.createElement('td');
    td.colSpan = COLUMNS.length + 1;
    const b = document.createElement('button');
    b.type = 'button'; b.className = 'group-toggle'; b.dataset.testid = 'jog-group-toggle';
    b.addEventListener('click', () => {
      if (this.open_groups.has(key)) this.open_groups.delete(key); else this.open_groups.add(key);
      this.render(this.last);
    });
    const text = document.createElement('span'); text.className = 'group-text';
    td.append(b, text);
    tr.appendChild(td);
    return tr;
  }

  fill_group(tr, item, open) {
    const ms = item.motions, n = ms.length;
    const first = ms[ms.length - 1].id, last = ms[0].id;
    const moved = sum(ms, (m) => m.summary?.distance_m ?? m.summary?.path_length_m);
    const incs = sum(ms, (m) => (Array.isArray(m.summary?.increments) ? m.summary.increments.reduce((a, b) => a + b, 0) : 0));
    const b = tr.querySelector('button');
    b.textContent = open ? '▾' : '▸';
    b.setAttribute('aria-expanded', String(open));
    b.setAttribute('aria-label', `${open ? 'hide' : 'show'} the ${n} jog session${n > 1 ? 's' : ''} ${first} to ${last}`);
    tr.dataset.count = String(n);
    tr.querySelector('.group-text').textContent =
      `${n} jog session${n > 1 ? 's' : ''} (${n > 1 ? `${first} – ${last}` : first}): ${incs} increments, ${moved.toFixed(3)} m moved`;
  }

  make_row(id) {
    const tr = document.createElement('tr');
    tr.dataset.testid = 'motion-row';
    tr.dataset.motionId = id;
    COLUMNS.forEach((c) => tr.appendChild(cell('', c)));
    tr.cells[3].dataset.testid = 'motion-completion';
    tr.cells[4].dataset.testid = 'motion-distance';
    tr.cells[7].dataset.testid = 'motion-increments';
    const td = document.createElement('td'); td.className = 'actions';
    const a = document.createElement('a');
    a.href = this.api.record_url(id);
    a.download = `motion-${id}.csv`;
    a.textContent = 'CSV';
    a.dataset.testid = 'motion-csv';
    a.setAttribute('aria-label', `download the record of motion ${id} as CSV`);
    const b = document.createElement('button');
    b.type = 'button'; b.textContent = 'Plot'; b.dataset.testid = 'motion-open';
    b.setAttribute('aria-label', `open the record of motion ${id} in the plots`);
    b.addEventListener('click', () => this.open(id, b));
    td.append(a, b);
    tr.appendChild(td);
    return tr;
  }

  fill_row(tr, m, s) {
    tr.dataset.status = m.status ?? '';
    tr.dataset.source = m.source ?? '';
    const moved = s.distance_m ?? s.path_length_m;
    const mode = (m.mode ?? s.mode ?? '–') + (m.source === 'live' ? ' · jog' : '');
    const texts = [m.id, mode, m.status ?? '–',
      f(s.completion_time_s, 1, 2), f(moved, 1, 3),
      f(s.max_tracking_error_m, 1e6, 1), f(s.rms_tracking_error_m, 1e6, 1),
      Array.isArray(s.increments) ? s.increments.join(' / ') : '–'];
    for (let i = 0; i < texts.length; i++) {
      const c = tr.cells[i], v = String(texts[i]);
      if (c.textContent !== v) c.textContent = v;
    }
    tr.cells[4].title = Number.isFinite(s.path_length_m) ? `measured ${f(moved, 1, 4)} m of a planned ${f(s.path_length_m, 1, 4)} m` : '';
    tr.title = (m.message ? m.message + '\n' : '') + (Object.keys(s).length ? 'Summary: ' + JSON.stringify(s) : 'No summary yet');
  }

  async open(id, btn) {
    btn.disabled = true;
    try {
      const csv = parse_csv(await this.api.get_text(this.api.record_url(id)));
      this.on_open(id, csv);
      this.err_el.textContent = '';
    } catch (e) {
      this.on_error(this.err_el, `Open record ${id}`, e);
    } finally {
      btn.disabled = false;
    }
  }
}
