<?xml version="1.0"?>
<!-- FlightGear generic protocol: the tanker of 'flightsim fly --visual fgfs:udpout:HOST:PORT', sent to PORT + 1
     (flightsim.aero.visual.TankerFeed: six float64 in network byte order). Copy this file into
     $FG_ROOT/Protocol/ and start fgfs with the command 'flightsim fly' prints (docs/fly.md). -->
<PropertyList>
  <generic>
    <input>
      <binary_mode>true</binary_mode>
      <chunk><name>latitude</name><type>double</type><node>/flightsim/tanker/latitude-deg</node></chunk>
      <chunk><name>longitude</name><type>double</type><node>/flightsim/tanker/longitude-deg</node></chunk>
      <chunk><name>altitude</name><type>double</type><node>/flightsim/tanker/altitude-ft</node></chunk>
      <chunk><name>heading</name><type>double</type><node>/flightsim/tanker/heading-deg</node></chunk>
      <chunk><name>pitch</name><type>double</type><node>/flightsim/tanker/pitch-deg</node></chunk>
      <chunk><name>roll</name><type>double</type><node>/flightsim/tanker/roll-deg</node></chunk>
    </input>
  </generic>
</PropertyList>
