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

  render(motions) {
    const rows = motions.map((m) => {
      const s = m.summary ?? {};
      const tr = document.createElement('tr');
      tr.dataset.testid = 'motion-row';
      tr.dataset.motionId = m.id;
      tr.dataset.status = m.status ?? '';
      tr.append(cell(m.id), cell(m.mode ?? s.mode ?? '–'), cell(m.status ?? '–'),
        cell(f(s.completion_time_s, 1, 2)), cell(f(s.path_length_m, 1, 3)),
        cell(f(s.max_tracking_error_m, 1000, 2)), cell(f(s.rms_tracking_error_m, 1000, 2)),
        cell(Array.isArray(s.increments) ? s.increments.join(' / ') : '–'));
      tr.cells[3].dataset.testid = 'motion-completion';
      tr.title = (m.message ? m.message + '\n' : '') + (Object.keys(s).length ? 'Summary: ' + JSON.stringify(s) : 'No summary yet');
      const td = document.createElement('td'); td.className = 'actions';
      const a = document.createElement('a');
      a.href = this.api.record_url(m.id);
      a.download = `motion-${m.id}.csv`;
      a.textContent = 'CSV';
      a.dataset.testid = 'motion-csv';
      a.setAttribute('aria-label', `download the record of motion ${m.id} as CSV`);
      const b = document.createElement('button');
      b.type = 'button'; b.textContent = 'Plot'; b.dataset.testid = 'motion-open';
      b.setAttribute('aria-label', `open the record of motion ${m.id} in the plots`);
      b.addEventListener('click', () => this.open(m.id, b));
      td.append(a, b);
      tr.appendChild(td);
      return tr;
    });
    this.tbody.replaceChildren(...rows);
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
