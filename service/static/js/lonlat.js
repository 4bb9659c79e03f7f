// Map coordinates -> lon/lat for the pointer readout, with no projection library: the
// inverse transverse Mercator (Krüger's series, 3 terms: well under a millimetre) for the
// transverse Mercator CRSs the rasters here use. Other CRSs get no lon/lat (null).

const GRS80 = { a: 6378137, f: 1 / 298.257222101 }; // WGS 84 differs by 0.1 mm here

// EPSG code -> {lon0 (degrees), k0, fe, fn}
function tmParameters(epsg) {
  if (epsg === 3006) return { lon0: 15, k0: 0.9996, fe: 500000, fn: 0 }; // SWEREF 99 TM
  if (epsg === 3067) return { lon0: 27, k0: 0.9996, fe: 500000, fn: 0 }; // ETRS-TM35FIN
  const utm = (zone, south) => ({ lon0: zone * 6 - 183, k0: 0.9996, fe: 500000,
    fn: south ? 10000000 : 0 });
  if (epsg > 32600 && epsg <= 32660) return utm(epsg - 32600, false); // WGS 84 / UTM N
  if (epsg > 32700 && epsg <= 32760) return utm(epsg - 32700, true); // WGS 84 / UTM S
  if (epsg > 25800 && epsg <= 25860) return utm(epsg - 25800, false); // ETRS89 / UTM
  return null;
}

// A function (x, y) -> [lon, lat] in degrees for `crs` ("EPSG:3006"), or null.
export function lonLatOf(crs) {
  const match = /^EPSG:(\d+)$/.exec(crs || '');
  const p = match && tmParameters(Number(match[1]));
  if (!p) return null;
  const n = GRS80.f / (2 - GRS80.f);
  const A = (GRS80.a / (1 + n)) * (1 + n * n / 4 + n ** 4 / 64);
  const beta = [n / 2 - (2 / 3) * n * n + (37 / 96) * n ** 3, n * n / 48 + n ** 3 / 15,
    (17 / 480) * n ** 3];
  const delta = [2 * n - (2 / 3) * n * n - 2 * n ** 3, (7 / 3) * n * n - (8 / 5) * n ** 3,
    (56 / 15) * n ** 3];
  return (x, y) => {
    const xi = (y - p.fn) / (p.k0 * A);
    const eta = (x - p.fe) / (p.k0 * A);
    let xi1 = xi;
    let eta1 = eta;
    beta.forEach((b, i) => {
      const j = 2 * (i + 1);
      xi1 -= b * Math.sin(j * xi) * Math.cosh(j * eta);
      eta1 -= b * Math.cos(j * xi) * Math.sinh(j * eta);
    });
    const chi = Math.asin(Math.sin(xi1) / Math.cosh(eta1));
    let phi = chi;
    delta.forEach((d, i) => { phi += d * Math.sin(2 * (i + 1) * chi); });
    const lon = p.lon0 + (Math.atan2(Math.sinh(eta1), Math.cos(xi1)) * 180) / Math.PI;
    return [lon, (phi * 180) / Math.PI];
  };
}
