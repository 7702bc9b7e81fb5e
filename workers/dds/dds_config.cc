#include "workers/dds/dds_config.h"

#include <link.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "sim/base/error.h"

namespace tom::dds {

namespace fs = std::filesystem;

namespace {

// Host names, IPv4/IPv6 addresses and interface names: letters, digits and
// . - _ : only; nothing that could break out of an XML attribute.
void check_name(const std::string& what, const std::string& s) {
  if (s.empty()) throw InputError(what + " is empty");
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || c == '_' || c == ':';
    if (!ok)
      throw InputError(what + " '" + s + "' has a character other than letters, digits, . - _ :");
  }
}

bool looks_like_address(const std::string& s) {
  if (s.find(':') != std::string::npos) return true;  // IPv6
  for (char c : s)
    if (!((c >= '0' && c <= '9') || c == '.')) return false;
  return true;
}

std::string lease_text(std::chrono::milliseconds ms) {
  return ms.count() % 1000 == 0 ? std::to_string(ms.count() / 1000) + "s"
                                : std::to_string(ms.count()) + "ms";
}

// XML text of a file path (paths are inserted as element text).
std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string this_host() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

int find_ddsc(dl_phdr_info* info, size_t, void* data) {
  const std::string name = info->dlpi_name ? info->dlpi_name : "";
  const auto slash = name.rfind('/');
  if (slash != std::string::npos && name.compare(slash + 1, 10, "libddsc.so") == 0) {
    *static_cast<std::string*>(data) = name.substr(0, slash);
    return 1;
  }
  return 0;
}

}  // namespace

std::vector<std::string> parse_peers(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream in(list);
  std::string item;
  int index = 0;
  while (std::getline(in, item, ',')) {
    ++index;
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    if (b == std::string::npos)
      throw InputError("--peers: entry " + std::to_string(index) + " of '" + list + "' is empty");
    out.push_back(item.substr(b, e - b + 1));
  }
  if (!list.empty() && list.back() == ',')
    throw InputError("--peers: '" + list + "' ends with a comma");
  if (out.empty()) throw InputError("--peers: no host given");
  return out;
}

std::string unicast_config(const UnicastConfig& s) {
  if (s.peers.empty()) throw InputError("unicast_config: no peers");
  for (const auto& p : s.peers) check_name("--peers entry", p);
  if (!s.interface.empty()) check_name("--interface", s.interface);
  if (s.max_participant_index < 1 || s.max_participant_index > 119)
    throw InputError("unicast_config: max_participant_index " +
                     std::to_string(s.max_participant_index) + " not in 1..119");
  if (s.participant_lease.count() <= 0)
    throw InputError("unicast_config: participant_lease must be positive");
  if (s.max_message_size < 1400 || s.max_message_size > 65000)
    throw InputError("unicast_config: max_message_size " + std::to_string(s.max_message_size) +
                     " not in 1400..65000");
  if (s.fragment_size < 1024 || s.fragment_size + 100 > s.max_message_size)
    throw InputError("unicast_config: fragment_size " + std::to_string(s.fragment_size) +
                     " must be >= 1024 and leave 100 bytes of max_message_size");
  std::ostringstream x;
  x << "<CycloneDDS xmlns=\"https://cdds.io/config\">"
    << "<Domain Id=\"any\">"
    << "<General>";
  if (!s.interface.empty())
    x << "<Interfaces><NetworkInterface " << (looks_like_address(s.interface) ? "address" : "name")
      << "=\"" << s.interface << "\"/></Interfaces>";
  x << "<AllowMulticast>false</AllowMulticast>"
    << "<MaxMessageSize>" << s.max_message_size << "B</MaxMessageSize>"
    << "<MaxRexmitMessageSize>" << s.max_message_size << "B</MaxRexmitMessageSize>"
    << "<FragmentSize>" << s.fragment_size << "B</FragmentSize>"
    << "</General>"
    << "<Discovery>"
    << "<ParticipantIndex>auto</ParticipantIndex>"
    << "<MaxAutoParticipantIndex>" << s.max_participant_index << "</MaxAutoParticipantIndex>"
    << "<Peers>";
  for (const auto& p : s.peers) x << "<Peer Address=\"" << p << "\"/>";
  x << "</Peers>"
    << "<LeaseDuration>" << lease_text(s.participant_lease) << "</LeaseDuration>"
    << "</Discovery>"
    << "<Internal>"
    << "<SocketReceiveBufferSize min=\"default\" max=\"8MiB\"/>"
    << "<SocketSendBufferSize min=\"64KiB\" max=\"4MiB\"/>"
    << "<Watermarks><WhcHigh>4MiB</WhcHigh><WhcHighInit>1MiB</WhcHighInit></Watermarks>"
    << "<MaxQueuedRexmitBytes>8MiB</MaxQueuedRexmitBytes>"
    << "</Internal>"
    << "</Domain>"
    << "</CycloneDDS>";
  return x.str();
}

PortRange ports(uint32_t domain, uint32_t max_participant_index) {
  if (max_participant_index < 1) throw InputError("ports: max_participant_index must be >= 1");
  PortRange r;
  const uint64_t base = 7400ull + 250ull * domain;
  r.multicast_discovery = static_cast<uint32_t>(base);
  r.multicast_data = static_cast<uint32_t>(base + 1);
  r.unicast_first = static_cast<uint32_t>(base + 10);
  const uint64_t last = base + 11 + 2ull * (max_participant_index - 1);
  if (last > 65535)
    throw InputError("ports: domain " + std::to_string(domain) + " with " +
                     std::to_string(max_participant_index) + " participant indices needs port " +
                     std::to_string(last) + " > 65535");
  r.unicast_last = static_cast<uint32_t>(last);
  return r;
}

SecurityFiles security_files(const std::string& dir, const std::string& host) {
  std::error_code ec;
  fs::path d = fs::absolute(dir, ec);
  if (ec || !fs::is_directory(d)) throw InputError("--secure: '" + dir + "' is not a folder");
  if (!fs::exists(d / "cert.pem")) {
    const std::string h = host.empty() ? this_host() : host;
    if (!fs::exists(d / h / "cert.pem"))
      throw InputError("--secure: neither " + (d / "cert.pem").string() + " nor " +
                       (d / h / "cert.pem").string() +
                       " exists (make them with deploy/security/make-pki.sh)");
    d /= h;
  }
  SecurityFiles f;
  f.ca = (d / "ca.pem").string();
  f.certificate = (d / "cert.pem").string();
  f.private_key = (d / "key.pem").string();
  f.governance = (d / "governance.p7s").string();
  f.permissions = (d / "permissions.p7s").string();
  for (const std::string* p :
       {&f.ca, &f.certificate, &f.private_key, &f.governance, &f.permissions})
    if (!fs::is_regular_file(*p))
      throw InputError("--secure: missing " + *p + " (made by deploy/security/make-pki.sh)");
  if (fs::is_regular_file(d / "crl.pem")) f.crl = (d / "crl.pem").string();
  f.dir = d.string();
  return f;
}

std::string security_plugin_dir() {
  std::string libdir;
  dl_iterate_phdr(find_ddsc, &libdir);
  std::vector<std::string> candidates;
  if (!libdir.empty()) {
    candidates.push_back(libdir + "/libddsc0debian");
    candidates.push_back(libdir);
  }
  for (const auto& c : candidates)
    if (fs::exists(c + "/libdds_security_auth.so") && fs::exists(c + "/libdds_security_ac.so") &&
        fs::exists(c + "/libdds_security_crypto.so"))
      return c;
  throw std::runtime_error(
      "DDS Security: Cyclone's plugins (libdds_security_auth.so, _ac, _crypto) are not in " +
      (libdir.empty() ? std::string("the folder of libddsc (libddsc not loaded)")
                      : libdir + "/libddsc0debian or " + libdir));
}

std::string security_config(const SecurityFiles& f, const std::string& plugin_dir) {
  const std::string dir = plugin_dir.empty() ? security_plugin_dir() : plugin_dir;
  // Cyclone splits a configuration list at commas, so no path may hold one.
  for (const std::string* p :
       {&dir, &f.ca, &f.certificate, &f.private_key, &f.governance, &f.permissions, &f.crl})
    if (p->find(',') != std::string::npos)
      throw InputError("DDS Security: path '" + *p + "' contains a comma");
  auto file = [](const std::string& p) { return "file:" + xml_escape(p); };
  auto lib = [&](const char* name, const char* init, const char* fini) {
    return std::string("<Library path=\"") + xml_escape(dir) + "/" + name + "\" initFunction=\"" +
           init + "\" finalizeFunction=\"" + fini + "\"/>";
  };
  std::ostringstream x;
  x << "<CycloneDDS xmlns=\"https://cdds.io/config\">"
    << "<Domain Id=\"any\">"
    << "<Security>"
    << "<Authentication>"
    << lib("libdds_security_auth.so", "init_authentication", "finalize_authentication")
    << "<IdentityCA>" << file(f.ca) << "</IdentityCA>"
    << "<IdentityCertificate>" << file(f.certificate) << "</IdentityCertificate>"
    << "<PrivateKey>" << file(f.private_key) << "</PrivateKey>";
  if (!f.crl.empty()) x << "<CRL>" << file(f.crl) << "</CRL>";
  x << "</Authentication>"
    << "<Cryptographic>" << lib("libdds_security_crypto.so", "init_crypto", "finalize_crypto")
    << "</Cryptographic>"
    << "<AccessControl>"
    << lib("libdds_security_ac.so", "init_access_control", "finalize_access_control")
    << "<PermissionsCA>" << file(f.ca) << "</PermissionsCA>"
    << "<Governance>" << file(f.governance) << "</Governance>"
    << "<Permissions>" << file(f.permissions) << "</Permissions>"
    << "</AccessControl>"
    << "</Security>"
    << "</Domain>"
    << "</CycloneDDS>";
  return x.str();
}

std::string host_config(const std::string& base, bool base_given, const HostOptions& o) {
  if (!o.peers.empty() && base_given)
    throw InputError("give either --peers or --dds-config, not both");
  if (!o.interface.empty() && o.peers.empty())
    throw InputError("--interface needs --peers (with --dds-config, name it in the file)");
  std::string config = base;
  if (!o.peers.empty()) {
    UnicastConfig u;
    u.peers = parse_peers(o.peers);
    u.interface = o.interface;
    config = unicast_config(u);
  }
  if (o.secure.empty()) return config;
  if (config.empty()) {
    const char* uri = std::getenv("CYCLONEDDS_URI");
    config = uri ? uri : "";
  }
  return join_configs({config, security_config(security_files(o.secure))});
}

std::string join_configs(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) {
    if (p.empty()) continue;
    if (!out.empty()) out += ",";
    out += p;
  }
  return out;
}

}  // namespace tom::dds
