// Reads a COPC file with the `copc` npm package (and laz-perf, which it decodes with): the
// info, every hierarchy page and every node's points, written as JSON for copc_test.cpp. With
// a LAZ file and its uncompressed LAS twin, also decodes the LAZ file with laz-perf's whole-file
// reader and says whether its records are the LAS file's, byte for byte.
//   node copc_read.js MODULES FILE.copc.laz OUT.json [FILE.laz FILE.las]
const fs = require('fs');
const path = require('path');
const [modules, file, out, lazFile, lasFile] = process.argv.slice(2);
const { Copc } = require(path.join(modules, 'node_modules', 'copc'));
const { createLazPerf } = require(path.join(modules, 'node_modules', 'laz-perf'));

async function lazperfRecords(lazPerf, name) {
  const bytes = fs.readFileSync(name);
  const ptr = lazPerf._malloc(bytes.length);
  lazPerf.HEAPU8.set(bytes, ptr);
  const z = new lazPerf.LASZip();
  try {
    z.open(ptr, bytes.length);
    const n = z.getCount(), len = z.getPointLength();
    const rec = lazPerf._malloc(len);
    const all = Buffer.alloc(n * len);
    for (let i = 0; i < n; ++i) {
      z.getPoint(rec);
      all.set(lazPerf.HEAPU8.subarray(rec, rec + len), i * len);
    }
    lazPerf._free(rec);
    return { n, len, all };
  } finally {
    z.delete();
    lazPerf._free(ptr);
  }
}

(async () => {
  const lazPerf = await createLazPerf();
  const copc = await Copc.create(file);
  const result = {
    header: {
      pointCount: copc.header.pointCount,
      pointDataRecordFormat: copc.header.pointDataRecordFormat,
      scale: copc.header.scale,
      offset: copc.header.offset,
    },
    info: { cube: copc.info.cube, spacing: copc.info.spacing },
    pages: 0,
    nodes: {},
  };
  const pages = [copc.info.rootHierarchyPage];
  const all = {};
  while (pages.length) {
    const h = await Copc.loadHierarchyPage(file, pages.shift());
    result.pages += 1;
    Object.assign(all, h.nodes);
    for (const p of Object.values(h.pages)) pages.push(p);
  }
  const rgb = copc.header.pointDataRecordFormat === 7 || copc.header.pointDataRecordFormat === 8;
  for (const [key, node] of Object.entries(all)) {
    const entry = { pointCount: node.pointCount, points: [] };
    if (node.pointCount > 0) {
      const view = await Copc.loadPointDataView(file, copc, node, { lazPerf });
      const dims = ['X', 'Y', 'Z', 'Intensity', 'PointSourceId'].concat(rgb ? ['Red', 'Green', 'Blue'] : []);
      const get = dims.map((d) => view.getter(d));
      for (let i = 0; i < view.pointCount; ++i) entry.points.push(get.map((g) => g(i)));
    }
    result.nodes[key] = entry;
  }
  if (lazFile) {
    const a = await lazperfRecords(lazPerf, lazFile);
    const las = fs.readFileSync(lasFile);
    const offset = las.readUInt32LE(96);
    const records = las.subarray(offset, offset + a.n * a.len);
    result.lazperf = { points: a.n, recordLength: a.len, same: Buffer.compare(records, a.all) === 0 };
  }
  fs.writeFileSync(out, JSON.stringify(result));
})().catch((e) => {
  console.error('copc_read.js: ' + (e && e.stack ? e.stack : e));
  process.exit(1);
});
