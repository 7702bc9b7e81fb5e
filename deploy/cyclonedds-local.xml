<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS 0.10 configuration for tomsweep on ONE host over loopback: the
  coordinator, its local workers, `tomsweep monitor` and the tests. Explained
  in docs/dds.md. tom::dds::local_config() generates the same settings (a test
  keeps the two in sync), so `tomsweep run` needs no file; point
  CYCLONEDDS_URI=file://$PWD/deploy/cyclonedds-local.xml at it for other
  programs on the same host.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <!-- Loopback only: nothing leaves the host, nothing from outside joins. -->
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <!-- lo has no MULTICAST flag: discovery is unicast to the peers below. -->
      <AllowMulticast>false</AllowMulticast>
      <!-- lo's MTU is 64 KiB: big datagrams cut a 1 MiB chunk into 17. -->
      <MaxMessageSize>65000B</MaxMessageSize>
      <MaxRexmitMessageSize>65000B</MaxRexmitMessageSize>
      <FragmentSize>64000B</FragmentSize>
    </General>
    <Discovery>
      <!-- Without multicast a participant finds the others by sending to the
           ports of every participant index 0..MaxAutoParticipantIndex-1 on each
           peer, so indices must be predictable (auto) and the range must hold
           every process of the domain on this host. Cyclone 0.10.2 hands out
           indices 0..MaxAutoParticipantIndex-1, so the default of 9 is the
           "Failed to find a free participant index" error of the 10th process;
           99 allows 99 processes. 119 is the most the port mapping allows. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>99</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
      <!-- How long a killed process stays known to the others. -->
      <LeaseDuration>10s</LeaseDuration>
    </Discovery>
    <Internal>
      <!-- Room for a few 1 MiB chunks in flight (net.core.rmem_max caps it). -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
      <SocketSendBufferSize min="64KiB" max="4MiB"/>
      <Watermarks>
        <WhcHigh>4MiB</WhcHigh>
        <WhcHighInit>1MiB</WhcHighInit>
      </Watermarks>
      <!-- Must hold the largest sample that may need a retransmit. -->
      <MaxQueuedRexmitBytes>8MiB</MaxQueuedRexmitBytes>
    </Internal>
  </Domain>
</CycloneDDS>
