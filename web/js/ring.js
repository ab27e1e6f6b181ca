// Fixed-capacity ring of numeric columns. Each value is written twice (at i and i + capacity), so
// the newest `len` values of a column are always one contiguous subarray: no copy to plot them.
// Memory is allocated once; pushing never allocates.

export class ColumnRing {
  constructor(capacity, ncols) {
    this.cap = capacity;
    this.ncols = ncols;
    this.cols = Array.from({ length: ncols }, () => new Float64Array(2 * capacity));
    this.head = 0;     // next write index, 0..cap-1
    this.len = 0;
    this.version = 0;  // bumps on every change, so readers redraw only when needed
  }

  clear() { this.head = 0; this.len = 0; this.version++; }

  /** values: array-like of ncols numbers. */
  push(values) {
    const h = this.head, c = this.cap;
    for (let k = 0; k < this.ncols; k++) {
      const v = values[k];
      const col = this.cols[k];
      col[h] = v;
      col[h + c] = v;
    }
    this.head = h + 1 === c ? 0 : h + 1;
    if (this.len < c) this.len++;
    this.version++;
  }

  /** Start index (into the doubled arrays) of the oldest retained value. */
  start() { return (this.head - this.len + this.cap) % this.cap; }

  /** Newest value of a column, or NaN when empty. */
  last(k) { return this.len ? this.cols[k][(this.head - 1 + this.cap) % this.cap] : NaN; }

  /** Contiguous views of the values at logical positions [from, len). */
  views(from = 0) {
    const s = this.start() + from, e = this.start() + this.len;
    return this.cols.map((col) => col.subarray(s, e));
  }

  /** First logical index whose column-k value is >= v (column k must be non-decreasing). */
  lower_bound(k, v) {
    const col = this.cols[k], s = this.start();
    let lo = 0, hi = this.len;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (col[s + mid] < v) lo = mid + 1; else hi = mid;
    }
    return lo;
  }
}
