// The route and its way points as files a GPS or QGIS opens: GeoJSON and GPX, both in
// lon/lat (WGS 84) as the API's `format: "geojson"` answers give them.

// One FeatureCollection: the route (LineString, the API's properties) and each way point.
export function geojson(route, waypoints) {
  const points = waypoints.geometry.coordinates.map((lonlat, i) => ({
    type: 'Feature',
    geometry: { type: 'Point', coordinates: lonlat },
    properties: { name: waypointName(i, waypoints.geometry.coordinates.length), index: i },
  }));
  return { type: 'FeatureCollection',
    features: [{ ...route, properties: { ...route.properties, name: 'least-cost route' } },
      ...points] };
}

function waypointName(i, count) {
  if (i === 0) return 'start';
  if (i === count - 1) return 'destination';
  return `WP${String(i).padStart(3, '0')}`;
}

const GPX_NAMESPACE = 'http://www.topografix.com/GPX/1/1'; // an XML name, never fetched
const xml = (s) => String(s).replace(/[<>&"]/g, (c) => ({ '<': '&lt;', '>': '&gt;',
  '&': '&amp;', '"': '&quot;' })[c]);
const fixed = (v) => v.toFixed(7);

// GPX 1.1: the way points as a route (<rte>, what a GPS navigates along) and as
// <wpt>s, the full least-cost path as a track (<trk>).
export function gpx(route, waypoints, name) {
  const wps = waypoints.geometry.coordinates;
  const pt = (tag, [lon, lat], label) => `<${tag} lat="${fixed(lat)}" lon="${fixed(lon)}">`
    + (label ? `<name>${xml(label)}</name>` : '') + `</${tag}>`;
  const p = route.properties;
  const desc = `cost ${p.cost_m.toFixed(1)} m GO-equivalent, length ${p.length_m.toFixed(1)} m`
    + (p.travel_time_s == null ? '' : `, travel time ${p.travel_time_s.toFixed(1)} s`)
    + `, raster ${p.raster}`;
  return ['<?xml version="1.0" encoding="UTF-8"?>',
    `<gpx version="1.1" creator="costrasterkit" xmlns="${GPX_NAMESPACE}">`,
    ...wps.map((c, i) => `  ${pt('wpt', c, waypointName(i, wps.length))}`),
    `  <rte><name>${xml(name)}</name><desc>${xml(desc)}</desc>`,
    ...wps.map((c, i) => `    ${pt('rtept', c, waypointName(i, wps.length))}`),
    '  </rte>',
    `  <trk><name>${xml(name)}</name><desc>${xml(desc)}</desc><trkseg>`,
    ...route.geometry.coordinates.map((c) => `    ${pt('trkpt', c)}`),
    '  </trkseg></trk>',
    '</gpx>', ''].join('\n');
}

// Hand `text` to the browser as a file download.
export function download(filename, text, type) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const link = document.createElement('a');
  link.href = url;
  link.download = filename;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
