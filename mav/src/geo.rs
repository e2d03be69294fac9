//! The local frame <-> WGS-84 mapping a ground station needs: the vehicle flies in a local ENU
//! frame whose origin is the mission's [`Home`]; GLOBAL_POSITION_INT, GPS_RAW_INT,
//! HOME_POSITION and the geofence carry lat/lon. The projection is PX4's `map_projection`
//! (azimuthal equidistant about the origin, Earth radius 6371 km), exact to well under a
//! millimetre over the few metres a mission spans.
use ccdrl_sitl::mission::Home;

/// Earth radius of PX4's projection, m.
pub const EARTH_RADIUS: f64 = 6_371_000.0;

/// Degrees x 1e7 (MAVLink's integer lat/lon), rounded.
pub fn e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}

/// The origin of a local frame and the projection about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Origin {
    home: Home,
    sin_lat: f64,
    cos_lat: f64,
}

impl Origin {
    /// The projection about `home`.
    pub fn new(home: Home) -> Self {
        let (sin_lat, cos_lat) = home.lat.to_radians().sin_cos();
        Origin { home, sin_lat, cos_lat }
    }

    /// The origin's geodetic position.
    pub fn home(&self) -> Home {
        self.home
    }

    /// Latitude and longitude (degrees) of the point `north`, `east` metres from the origin.
    pub fn to_global(&self, north: f64, east: f64) -> (f64, f64) {
        let (x, y) = (north / EARTH_RADIUS, east / EARTH_RADIUS);
        let c = (x * x + y * y).sqrt();
        if c < 1e-15 {
            return (self.home.lat, self.home.lon);
        }
        let (sin_c, cos_c) = c.sin_cos();
        let lat = (cos_c * self.sin_lat + x * sin_c * self.cos_lat / c).asin();
        let lon = self.home.lon.to_radians() + (y * sin_c).atan2(c * self.cos_lat * cos_c - x * self.sin_lat * sin_c);
        (lat.to_degrees(), lon.to_degrees())
    }

    /// North and east metres from the origin of the point at `lat`, `lon` (degrees).
    pub fn to_local(&self, lat: f64, lon: f64) -> (f64, f64) {
        let (sin_lat, cos_lat) = lat.to_radians().sin_cos();
        let d_lon = (lon - self.home.lon).to_radians();
        let cos_d_lon = d_lon.cos();
        let arg = (self.sin_lat * sin_lat + self.cos_lat * cos_lat * cos_d_lon).clamp(-1.0, 1.0);
        let c = arg.acos();
        let k = if c.abs() > 1e-15 { c / c.sin() } else { 1.0 };
        let north = k * (self.cos_lat * sin_lat - self.sin_lat * cos_lat * cos_d_lon) * EARTH_RADIUS;
        let east = k * cos_lat * d_lon.sin() * EARTH_RADIUS;
        (north, east)
    }

    /// [`Origin::to_local`] of integer lat/lon (degrees x 1e7).
    pub fn to_local_e7(&self, lat: i32, lon: i32) -> (f64, f64) {
        self.to_local(lat as f64 * 1e-7, lon as f64 * 1e-7)
    }

    /// [`Origin::to_global`] as integer lat/lon (degrees x 1e7).
    pub fn to_global_e7(&self, north: f64, east: f64) -> (i32, i32) {
        let (lat, lon) = self.to_global(north, east);
        (e7(lat), e7(lon))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_maps_to_lat_lon_and_back() {
        let o = Origin::new(Home::default());
        for (n, e) in [(0.0, 0.0), (1.0, -2.0), (-0.707, 0.2), (150.0, 300.0)] {
            let (lat, lon) = o.to_global(n, e);
            let (n2, e2) = o.to_local(lat, lon);
            assert!((n - n2).abs() < 1e-6 && (e - e2).abs() < 1e-6, "{n} {e} -> {n2} {e2}");
        }
        // One metre north is 1/111195 degree of latitude.
        let (lat, _) = o.to_global(1.0, 0.0);
        assert!(((lat - Home::default().lat) * 111_195.0 - 1.0).abs() < 1e-3);
    }

    #[test]
    fn integer_lat_lon_resolve_about_a_centimetre() {
        let o = Origin::new(Home::default());
        let (lat, lon) = o.to_global_e7(0.2, 0.707);
        let (n, e) = o.to_local_e7(lat, lon);
        assert!((n - 0.2).abs() < 0.006 && (e - 0.707).abs() < 0.006, "{n} {e}");
    }
}
