// Plot scales that a lone spike does not set: the top is the largest 5-sample running median, so
// a sample or two far above their neighbours (a reference jump, a dropped message) are clipped
// instead of squashing everything else to the bottom of the plot.

const win = new Float64Array(5); // scratch: no allocation per frame

function median5(arr, i) {
  for (let k = 0; k < 5; k++) {
    const v = arr[i - 2 + k];
    let j = k;
    while (j > 0 && win[j - 1] > v) { win[j] = win[j - 1]; j--; }
    win[j] = v;
  }
  return win[2];
}

/** {top, peak} of a numeric array: top ignores spikes up to two samples wide, peak is the plain maximum. */
export function robust_max(arr) {
  const n = arr.length;
  let peak = 0;
  for (let i = 0; i < n; i++) { const v = arr[i]; if (v > peak) peak = v; }
  if (n < 5) return { top: peak, peak };
  let top = 0;
  for (let i = 2; i < n - 2; i++) {
    if (!(arr[i] > top) && !(arr[i - 1] > top) && !(arr[i + 1] > top)) continue; // the median needs 3 of 5 above top
    const m = median5(arr, i);
    if (m > top) top = m;
  }
  return { top, peak };
}
