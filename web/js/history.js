// Motion history: the server's motion list with each motion's summary, its CSV record, and
// opening a record into the plots and the 3D view.

const FINAL = new Set(['done', 'stopped', 'failed']);
const MAX_ROWS = 50;

function cell(text) { const td = document.createElement('td'); td.textContent = text; return td; }
function f(v, scale = 1, digits = 3) { return typeof v === 'number' && Number.isFinite(v) ? (v * scale).toFixed(digits) : '–'; }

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

export class History {
  constructor({ api, tbody, on_error, on_open, err_el }) {
    this.api = api;
    this.tbody = tbody;
    this.on_error = on_error;
    this.on_open = on_open;
    this.err_el = err_el;
    this.details = new Map(); // id -> motion object with summary (only final ones are cached)
    this.busy = false;
    this.again = false;
  }

  async refresh() {
    if (this.busy) { this.again = true; return; }
    this.busy = true;
    try {
      const list = (await this.api.motions()).motions ?? [];
      const recent = list.slice(-MAX_ROWS).reverse();
      await Promise.all(recent.map(async (m) => {
        const cached = this.details.get(m.id);
        if (cached && FINAL.has(cached.status)) return;
        try { this.details.set(m.id, await this.api.motion(m.id)); } catch { this.details.set(m.id, m); }
      }));
      const keep = new Set(recent.map((m) => m.id));
      for (const id of this.details.keys()) if (!keep.has(id)) this.details.delete(id); // bounded
      this.render(recent.map((m) => ({ ...m, ...(this.details.get(m.id) ?? {}) })));
      this.err_el.textContent = '';
    } catch (e) {
      this.on_error(this.err_el, 'Motion history', e);
    } finally {
      this.busy = false;
      if (this.again) { this.again = false; this.refresh(); }
    }
  }

  /** Updates the table in place: rows are kept by motion id, and only a row whose figures changed
   *  is rewritten, so a refresh after each motion touches one or two rows, not the whole table. */
  render(motions) {
    this.rows ??= new Map(); // id -> {tr, sig}
    const want = [];
    const keep = new Set();
    for (const m of motions) {
      const s = m.summary ?? {};
      const sig = JSON.stringify([m.mode, m.status, m.message, s]);
      let row = this.rows.get(m.id);
      if (!row) { row = { tr: this.make_row(m.id), sig: null }; this.rows.set(m.id, row); }
      if (row.sig !== sig) { this.fill_row(row.tr, m, s); row.sig = sig; }
      keep.add(m.id);
      want.push(row.tr);
    }
    for (const [id, row] of this.rows) if (!keep.has(id)) { row.tr.remove(); this.rows.delete(id); }
    // Put the rows in order, moving only those that are out of place (usually: one new row at the top).
    let at = this.tbody.firstElementChild;
    for (const tr of want) {
      if (tr === at) { at = at.nextElementSibling; continue; }
      this.tbody.insertBefore(tr, at);
    }
    while (at) { const next = at.nextElementSibling; at.remove(); at = next; }
  }

  make_row(id) {
    const tr = document.createElement('tr');
    tr.dataset.testid = 'motion-row';
    tr.dataset.motionId = id;
    for (let i = 0; i < 8; i++) tr.appendChild(cell(''));
    tr.cells[3].dataset.testid = 'motion-completion';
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
    const texts = [m.id, m.mode ?? s.mode ?? '–', m.status ?? '–',
      f(s.completion_time_s, 1, 2), f(s.path_length_m, 1, 3),
      f(s.max_tracking_error_m, 1000, 2), f(s.rms_tracking_error_m, 1000, 2),
      Array.isArray(s.increments) ? s.increments.join(' / ') : '–'];
    for (let i = 0; i < texts.length; i++) {
      const c = tr.cells[i], v = String(texts[i]);
      if (c.textContent !== v) c.textContent = v;
    }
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
