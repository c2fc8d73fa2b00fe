// The validation report table of the demo (accuracy and precision per point and overall, in cm,
// degrees and px; data loss %), from tracker.validate()'s ValidationReport.

const fmt = (v, d) => (v === null || v === undefined || !Number.isFinite(v) ? '–' : v.toFixed(d));

/**
 * Fill `table` (a <table>) with the report.
 * @param {HTMLTableElement} table
 * @param {import('../tracker/metrics.js').ValidationReport} report
 */
export function renderValidationReport(table, report) {
  const head = ['Point', 'Target (x, y)', 'Samples', 'Valid', 'Data loss %',
    'Accuracy cm', 'Accuracy °', 'Accuracy px', 'Precision cm', 'Precision °', 'Precision px'];
  const row = (cells, tag = 'td') => `<tr>${cells.map((c) => `<${tag}>${c}</${tag}>`).join('')}</tr>`;
  const figures = (r) => [
    fmt(r.dataLossPct, 1),
    fmt(r.accuracy.cm, 2), fmt(r.accuracy.deg, 2), fmt(r.accuracy.px, 0),
    fmt(r.precision.cm, 2), fmt(r.precision.deg, 2), fmt(r.precision.px, 0),
  ];
  const body = report.points.map((p, i) =>
    row([String(i + 1), `${fmt(p.target[0], 2)}, ${fmt(p.target[1], 2)}`, String(p.samples), String(p.valid), ...figures(p)]));
  const o = report.overall;
  table.innerHTML = `<caption>Validation: accuracy = mean offset from the dot, precision = RMS sample-to-sample distance;
degrees from the estimated face distance.</caption>
<thead>${row(head, 'th')}</thead>
<tbody>${body.join('')}</tbody>
<tfoot>${row(['Overall', '', String(o.samples), String(o.valid), ...figures(o)], 'th')}</tfoot>`;
}
