"""Renders a forecast's surfacings.geojson on a web map, as a browser shows it (docs/forecast.md).

    npm install --prefix /tmp/leaf leaflet@1.9.4          # the map library (npm registry)
    apt-get install chromium                              # headless browser (Debian)
    .venv/bin/python docs/forecast/render_map.py FORECAST_DIR docs/forecast/map.png [--leaflet /tmp/leaf]

The page is Leaflet 1.9.4 with the GeoJSON loaded by L.geoJSON exactly as written by
`glider-sim forecast`. This machine has no network, so there are no map tiles: the basemap is the
forecast's bathymetry (the GEBCO-layout sample) drawn as an image overlay in its lat/lon bounds.
Chromium takes the screenshot headless.
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def bathymetry_png(path: Path, bounds: tuple[float, float, float, float]) -> str:
    """The GEBCO-layout file inside (south, west, north, east) as a base64 PNG (depth shaded, contours)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import xarray as xr

    south, west, north, east = bounds
    ds = xr.open_dataset(path)
    sub = ds["elevation"].sel(lat=slice(south, north), lon=slice(west, east))
    depth = -sub.values.astype(float)
    fig = plt.figure(
        figsize=(8, 8 * (north - south) / ((east - west) * np.cos(np.radians(0.5 * (south + north)))))
    )
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(depth, origin="lower", cmap="Blues", extent=(west, east, south, north), aspect="auto")
    cs = ax.contour(
        sub.lon, sub.lat, depth, levels=np.arange(0, 5000, 100), colors="k", linewidths=0.4, alpha=0.6
    )
    ax.clabel(cs, fontsize=7, fmt="%d m")
    ax.set_axis_off()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    ds.close()
    return base64.b64encode(buf.getvalue()).decode()


def page(geo: dict, leaflet: Path, png: str, bounds: tuple[float, float, float, float], title: str) -> str:
    js = (leaflet / "node_modules/leaflet/dist/leaflet.js").read_text()
    css = (leaflet / "node_modules/leaflet/dist/leaflet.css").read_text()
    south, west, north, east = bounds
    return f"""<!doctype html><html><head><meta charset="utf-8"><style>{css}
html, body, #map {{ margin: 0; height: 100%; }}
.lbl {{ font: 12px sans-serif; background: #fff; padding: 4px; }}
</style><script>{js}</script></head><body><div id="map"></div><script>
const geo = {json.dumps(geo)};
const map = L.map('map', {{zoomSnap: 0.1}});
L.imageOverlay('data:image/png;base64,{png}', [[{south}, {west}], [{north}, {east}]],
               {{opacity: 0.9}}).addTo(map);
const layer = L.geoJSON(geo, {{
  style: f => ({{color: f.properties.stroke || '#333', weight: f.properties.kind === 'bounding_box' ? 1 : 2,
                 dashArray: f.properties.kind === 'watch_circle' ? '6 4' : null,
                 fillColor: f.properties.fill || '#000', fillOpacity: f.properties['fill-opacity'] ?? 0.1}}),
  pointToLayer: (f, ll) => L.circleMarker(ll, {{radius: f.properties.kind === 'start' ? 6 : 3, weight: 1,
                 color: f.properties['marker-color']
                        || (f.properties.kind === 'failed_member' ? '#000' : '#222'),
                 fillOpacity: 0.9}}),
  onEachFeature: (f, l) => {{ if (f.properties.kind === 'ellipse_95')
      l.bindTooltip('surfacing ' + f.properties.surfacing + ': P(inside) '
                    + f.properties.p_inside_watch_circle,
                    {{permanent: true, className: 'lbl'}}); }}
}}).addTo(map);
map.fitBounds(layer.getBounds().pad(0.15));
L.control.scale({{imperial: false}}).addTo(map);
const t = L.control({{position: 'topright'}}); t.onAdd = () => {{ const d = L.DomUtil.create('div', 'lbl');
d.innerHTML = {json.dumps(title)}; return d; }}; t.addTo(map);
</script></body></html>"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("forecast_dir")
    ap.add_argument("out_png")
    ap.add_argument("--leaflet", default="/tmp/leaf", help="npm prefix holding node_modules/leaflet")
    ap.add_argument("--bathymetry", default=str(ROOT / "config/ocean/izu_gebco_sample.nc"))
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args()
    geo = json.loads((Path(args.forecast_dir) / "surfacings.geojson").read_text())
    summary = json.loads((Path(args.forecast_dir) / "summary.json").read_text())
    pts = np.array([c for f in geo["features"] for c in _coords(f["geometry"])])
    pad = 0.06  # the basemap reaches past the fitted view
    bounds = (pts[:, 1].min() - pad, pts[:, 0].min() - pad, pts[:, 1].max() + pad, pts[:, 0].max() + pad)
    title = (
        f"surfacings.geojson in Leaflet: {summary['members']} members, {summary['hours']:g} h from "
        f"{summary['start_time_utc']}<br>95 % ellipses, bounding boxes, watch circle; basemap: the sample "
        "bathymetry (synthetic, GEBCO layout)"
    )
    html = page(geo, Path(args.leaflet), bathymetry_png(Path(args.bathymetry), bounds), bounds, title)
    with tempfile.TemporaryDirectory() as tmp:
        index = Path(tmp) / "map.html"
        index.write_text(html)
        subprocess.run(
            [
                args.chromium,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
                f"--screenshot={Path(args.out_png).resolve()}",
                "--window-size=1000,900",
                "--virtual-time-budget=3000",
                index.as_uri(),
            ],
            check=True,
            capture_output=True,
        )
    print(f"wrote {args.out_png}")


def _coords(geom: dict):
    if geom["type"] == "Point":
        yield geom["coordinates"]
    elif geom["type"] == "MultiPoint":
        yield from geom["coordinates"]
    elif geom["type"] == "Polygon":
        for ring in geom["coordinates"]:
            yield from ring


if __name__ == "__main__":
    main()
