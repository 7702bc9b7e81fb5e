// Cyclone DDS configurations for campaigns that span several hosts: unicast
// discovery over a list of peers, and DDS Security with Cyclone's built-in
// plugins (authentication, access control, encryption). Every function here
// only builds strings and reads files; none calls Cyclone. The returned XML is
// given to tom::dds::Participant (several configurations may be joined with
// join_configs: Cyclone merges them, later ones winning). docs/deploy.md
// explains every setting. All functions are thread-safe (no shared state).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace tom::dds {

// Settings of unicast_config(); the defaults are those of
// deploy/cyclonedds-unicast.xml.in (a test keeps them in sync).
struct UnicastConfig {
  // Every host of the campaign (names or IPv4 addresses), this one included,
  // so that the same list works on every host. At least one.
  std::vector<std::string> peers;
  // The network interface to use: a name ("eth0") or an IPv4 address; empty
  // lets Cyclone pick the first suitable one.
  std::string interface;
  // Cyclone's MaxAutoParticipantIndex: at most this many tomsweep processes
  // per host and domain (each probes this many ports on every peer); 1..119.
  uint32_t max_participant_index = 20;
  // Participant lease: how long a silent host stays known to the others. 30 s
  // rides out a network blip without losing matches or reliable data in
  // flight; a dead worker is still noticed after its liveliness lease (5 s).
  std::chrono::milliseconds participant_lease{30000};
  // UDP payload per datagram and DDSI fragment size (docs/deploy.md: why
  // these values for a 1500-byte Ethernet MTU).
  uint32_t max_message_size = 14720;
  uint32_t fragment_size = 1344;
};

// The Cyclone XML for one host of a multi-host campaign: multicast off,
// discovery by unicast to every peer's ports of participant indices
// 0..max_participant_index-1, buffers for 1 MiB dataset chunks. Valid for any
// domain id. Throws InputError on an empty peer list, a peer or
// interface with characters that cannot be in a host name or address, or
// out-of-range settings.
std::string unicast_config(const UnicastConfig& settings);

// Parses "host1,host2,..." (spaces around names ignored); throws
// InputError naming the bad entry on an empty name.
std::vector<std::string> parse_peers(const std::string& list);

// The DDS domain ids tomsweep accepts: 0..kMaxDomain, the last whose ports
// (ports() with the most participant indices a configuration allows, 119)
// stay within 65535. The one source of the number in --domain's check and the
// docs (README, docs/deploy.md, docs/dds.md; a test compares them).
inline constexpr uint32_t kMaxDomain = 231;
// The domain ids docs/deploy.md recommends: 0..kMaxRecommendedDomain, the
// last whose ports (UnicastConfig's 20 participant indices) stay below
// Linux's ephemeral port range (32768 on).
inline constexpr uint32_t kMaxRecommendedDomain = 101;

// The UDP ports a host's tomsweep processes use on `domain` with participant
// indices 0..max_participant_index-1 (Cyclone's defaults: base 7400, domain
// gain 250, participant gain 2, offsets 0/1 multicast, 10/11 unicast).
struct PortRange {
  uint32_t multicast_discovery = 0;  // 7400 + 250 d
  uint32_t multicast_data = 0;       // 7401 + 250 d
  uint32_t unicast_first = 0;        // 7410 + 250 d  (index 0, discovery)
  uint32_t unicast_last = 0;         // 7411 + 250 d + 2 (max-1)  (last index, data)
};
// Throws InputError if a port would pass 65535.
PortRange ports(uint32_t domain, uint32_t max_participant_index);

// The files of one host's DDS Security identity, as deploy/security/make-pki.sh
// writes them into OUT/<host>/.
struct SecurityFiles {
  std::string ca;           // ca.pem: the campaign CA (identity and permissions CA)
  std::string certificate;  // cert.pem: this host's identity, signed by the CA
  std::string private_key;  // key.pem
  std::string governance;   // governance.p7s, signed by the CA
  std::string permissions;  // permissions.p7s, signed by the CA
  std::string crl;          // crl.pem: certificates the CA revoked; empty if absent
  std::string dir;          // the host folder holding them
};

// Finds a host's security files: `dir` itself if it holds cert.pem, else
// dir/<host>/ (host: this machine's host name if empty). Returns absolute
// paths. Throws InputError naming the first missing file (crl.pem is
// optional; when there, every handshake checks the peer against it).
SecurityFiles security_files(const std::string& dir, const std::string& host = {});

// The folder holding Cyclone's security plugins (libdds_security_auth.so,
// _ac, _crypto): next to the loaded libddsc, or in its libddsc0debian/
// subfolder as Debian ships them. Throws std::runtime_error if not found.
std::string security_plugin_dir();

// The <Security> configuration for these files (plugins named by full path
// in plugin_dir; empty: security_plugin_dir()). Valid for any domain id.
// Every participant of the campaign must use the same CA and governance.
// Throws InputError if a path holds a comma (Cyclone splits lists there).
std::string security_config(const SecurityFiles& files, const std::string& plugin_dir = {});

// Joins configuration strings the way Cyclone reads a list (comma-separated,
// later ones override earlier ones); empty parts are skipped. A part that is
// empty on purpose means "CYCLONEDDS_URI": pass getenv's value instead.
std::string join_configs(const std::vector<std::string>& parts);

// What a command's --peers, --interface and --secure options say.
struct HostOptions {
  std::string peers;      // "h1,h2,h3"; empty: not given
  std::string interface;  // with peers only
  std::string secure;     // a make-pki.sh folder; empty: no DDS Security
};

// The participant configuration of a command. `base` is what --dds-config
// resolved to (XML or file URI; empty: CYCLONEDDS_URI / Cyclone's default),
// `base_given` whether the user chose it. --peers replaces the base by
// unicast_config(peers, interface); --secure appends security_config() to
// the result (to $CYCLONEDDS_URI when the base is empty). Throws
// InputError on --peers together with --dds-config, --interface without
// --peers, or a bad peer list or security folder.
std::string host_config(const std::string& base, bool base_given, const HostOptions& options);

}  // namespace tom::dds
