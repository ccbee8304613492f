# A field site of about 1.2 km x 1 km on a coast at 48.30 N, 4.50 W (maps/coast-site.geojson,
# made by tools/make_field_site.py; lon/lat, WGS 84): ground to the north-west, a band of
# shallow water along the shore that both species use, deep water for the turtles only, and
# an island in the deep water. The frame is the local azimuthal equidistant projection centred
# on the origin: x east, y north, in metres. Amphibious turtles (1.5 m/s) and ground rabbits
# cover a density of where events matter: the shore, the island's landing and a channel.
name: field-coast
description: >-
  Field site on a coast (1.2 km x 1 km, lon/lat map): ground, shallows, deep water and an
  island; amphibious and ground robots at 1.5 m/s.
geo: {crs: local, lon: -4.5, lat: 48.3}
arena: {xmin: -600.0, xmax: 600.0, ymin: -500.0, ymax: 500.0}
geometry: {tolerance: 0.01}
terrains:
  - name: shallow
    map: {file: maps/coast-site.geojson}
  - name: deep
    map: {file: maps/coast-site.geojson}
  - name: ground
    rest: true
species:
  rabbit: {terrains: [ground, shallow]}
  turtle: {terrains: [ground, shallow, deep]}
density:
  kind: mixture
  components:
    - {weight: 2.0, mean: [-250.0, 230.0], covariance: [[14400.0, -4000.0], [-4000.0, 8100.0]]}
    - {weight: 1.5, mean: [150.0, 80.0], covariance: [[10000.0, 0.0], [0.0, 6400.0]]}
    - {weight: 1.0, mean: [260.0, -230.0], covariance: [[8100.0, 0.0], [0.0, 8100.0]]}
    - {weight: 1.0, mean: [-100.0, -250.0], covariance: [[22500.0, 0.0], [0.0, 10000.0]]}
team:
  - {species: rabbit, position: [-500.0, 400.0]}
  - {species: rabbit, position: [-400.0, 420.0]}
  - {species: rabbit, position: [-300.0, 440.0]}
  - {species: rabbit, position: [-200.0, 450.0]}
  - {species: rabbit, position: [-100.0, 460.0]}
  - {species: rabbit, position: [0.0, 470.0]}
  - {species: turtle, position: [-550.0, 300.0]}
  - {species: turtle, position: [-520.0, 200.0]}
  - {species: turtle, position: [-480.0, 100.0]}
  - {species: turtle, position: [-560.0, 0.0]}
controller: {gain: 0.05}
filter: {speed_limit: 1.5, safety_distance: 3.0}
simulation: {dt: 0.5, steps: 1200, tolerance: 0.01, partition: capable, backend: exact}
