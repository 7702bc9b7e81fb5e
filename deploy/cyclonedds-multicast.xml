<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS 0.10 configuration for a tomsweep campaign on ONE LAN segment
  where multicast works: nothing to list, hosts find each other by SPDP
  multicast (239.255.0.1). Use with CYCLONEDDS_URI=file:///etc/tomsweep/cyclonedds.xml
  and no --dds-config / --peers. Explained in docs/deploy.md. Sizes and buffers
  as in cyclonedds-unicast.xml.in.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <!-- Cyclone picks the first multicast-capable interface; name it
           (<NetworkInterface name="eth0"/>) on hosts with several. -->
      <Interfaces>
        <NetworkInterface autodetermine="true"/>
      </Interfaces>
      <AllowMulticast>true</AllowMulticast>
      <MaxMessageSize>14720B</MaxMessageSize>
      <MaxRexmitMessageSize>14720B</MaxRexmitMessageSize>
      <FragmentSize>1344B</FragmentSize>
    </General>
    <Discovery>
      <!-- Fixed ports for the firewall: multicast 7400+250*domain (+1 data),
           unicast 7400+250*domain+10 .. +11+2*19. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <LeaseDuration>30s</LeaseDuration>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize min="default" max="8MiB"/>
      <SocketSendBufferSize min="64KiB" max="4MiB"/>
      <Watermarks>
        <WhcHigh>4MiB</WhcHigh>
        <WhcHighInit>1MiB</WhcHighInit>
      </Watermarks>
      <MaxQueuedRexmitBytes>8MiB</MaxQueuedRexmitBytes>
    </Internal>
  </Domain>
</CycloneDDS>
