// How figures are shown. tests/test_page.py formats the API's numbers the same way.

export function duration(seconds) {
  const whole = Math.round(seconds);
  const hours = Math.floor(whole / 3600);
  const minutes = Math.floor((whole % 3600) / 60);
  const secs = whole % 60;
  if (hours) return `${hours} h ${minutes} min`;
  if (minutes) return `${minutes} min ${secs} s`;
  return `${secs} s`;
}

export function seconds(value) {
  return `${value.toFixed(1)} s (${duration(value)})`;
}

export function metres(value) {
  return value >= 1000 ? `${(value / 1000).toFixed(2)} km` : `${value.toFixed(1)} m`;
}

export function area(squareMetres) {
  return squareMetres >= 1e6 ? `${(squareMetres / 1e6).toFixed(3)} km²`
    : `${Math.round(squareMetres)} m²`;
}

export function fraction(value) {
  return value.toFixed(4);
}

export function point(xy) {
  return `${xy[0].toFixed(1)}, ${xy[1].toFixed(1)}`;
}

export function cell(echo) {
  return `col ${echo.col}, row ${echo.row}, r = ${echo.resistance.toFixed(3)}`;
}

export function lonLat([lon, lat]) {
  return `${Math.abs(lat).toFixed(5)}° ${lat < 0 ? 'S' : 'N'}, `
    + `${Math.abs(lon).toFixed(5)}° ${lon < 0 ? 'W' : 'E'}`;
}
