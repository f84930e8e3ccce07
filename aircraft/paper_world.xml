<?xml version="1.0"?>
<!--
  The paper's world: a non-rotating spherical planet whose surface gravity is the
  paper's g = 9.796 m/s^2 ("Simulation Tests"). Non-rotating, so the local frame is
  inertial as the paper assumes (no Coriolis or centrifugal drift); spherical with
  J2 = 0, so gravity at the origin is GM / R^2 exactly.
  R = 6378137 m (WGS84 equatorial radius); GM = 9.796 * R^2 = 3.98507e14 m^3/s^2,
  the figure written below.
  aircraft/model.py reads R and GM from this file.
-->
<planet name="paper-world">
  <semimajor_axis unit="M"> 6378137.0 </semimajor_axis>
  <semiminor_axis unit="M"> 6378137.0 </semiminor_axis>
  <rotation_rate unit="RAD/SEC"> 0.0 </rotation_rate>
  <GM unit="M3/SEC2"> 3.98507467063e14 </GM>
  <J2> 0.0 </J2>
</planet>
