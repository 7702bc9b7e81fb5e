#include "workers/protocol/senders.h"

#include <openssl/bio.h>
#include <openssl/pem.h>
#include <openssl/sha.h>
#include <openssl/x509.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "sim/base/error.h"

namespace tom::protocol {

namespace fs = std::filesystem;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError("--secure: cannot read " + p.string());
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct CrlFree {
  void operator()(X509_CRL* c) const { X509_CRL_free(c); }
};

std::unique_ptr<BIO, BioFree> bio_of(const std::string& text) {
  return std::unique_ptr<BIO, BioFree>(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
}

std::string rfc2253(const X509_NAME* name) {
  std::unique_ptr<BIO, BioFree> b(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(b.get(), name, 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(b.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

}  // namespace

std::array<uint8_t, 6> subject_guid_prefix(const std::vector<uint8_t>& der) {
  unsigned char h[SHA256_DIGEST_LENGTH];
  SHA256(der.data(), der.size(), h);
  // As Cyclone's get_adjusted_participant_guid: a flag bit, then the hash
  // shifted right by one bit.
  std::array<uint8_t, 6> p{};
  uint8_t carry = 0x80;
  for (int i = 0; i < 6; ++i) {
    p[i] = static_cast<uint8_t>(carry | (h[i] >> 1));
    carry = static_cast<uint8_t>(h[i] << 7);
  }
  return p;
}

void Roster::add(const std::string& cert_pem, const std::string& crl_pem, const std::string& what) {
  auto b = bio_of(cert_pem);
  std::unique_ptr<X509, X509Free> cert(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
  if (!cert) throw InputError("--secure: " + what + " is not a PEM certificate");
  const X509_NAME* name = X509_get_subject_name(cert.get());
  unsigned char* der = nullptr;
  const int n = i2d_X509_NAME(name, &der);
  if (n <= 0) throw InputError("--secure: " + what + ": unreadable subject");
  const std::vector<uint8_t> bytes(der, der + n);
  OPENSSL_free(der);
  Entry e;
  e.subject = rfc2253(name);
  if (!crl_pem.empty()) {
    auto cb = bio_of(crl_pem);
    std::unique_ptr<X509_CRL, CrlFree> crl(
        PEM_read_bio_X509_CRL(cb.get(), nullptr, nullptr, nullptr));
    if (!crl) throw InputError("--secure: the CRL next to " + what + " is not a PEM CRL");
    X509_REVOKED* rev = nullptr;
    e.revoked = X509_CRL_get0_by_cert(crl.get(), &rev, cert.get()) == 1;
  }
  // A subject issued again (a new key after revocation) keeps the revoked
  // mark only if every certificate with that subject is revoked: the GUID
  // prefix tells subjects apart, not certificates; the handshake's CRL check
  // is what refuses the old certificate itself.
  const auto prefix = subject_guid_prefix(bytes);
  auto it = by_prefix_.find(prefix);
  if (it == by_prefix_.end())
    by_prefix_.emplace(prefix, e);
  else
    it->second.revoked = it->second.revoked && e.revoked;
}

Roster Roster::load(const std::string& dir) {
  Roster r;
  const fs::path crl_path = fs::path(dir) / "crl.pem";
  const std::string crl = fs::exists(crl_path) ? read_text(crl_path) : std::string();
  const fs::path peers = fs::path(dir) / "peers";
  if (!fs::is_directory(peers)) return r;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(peers))
    if (e.path().extension() == ".pem") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) r.add(read_text(f), crl, f.string());
  return r;
}

const Roster::Entry* Roster::find(const dds::Guid& g) const {
  std::array<uint8_t, 6> p{};
  std::copy(g.begin(), g.begin() + 6, p.begin());
  const auto it = by_prefix_.find(p);
  return it == by_prefix_.end() ? nullptr : &it->second;
}

Senders::Senders(bool secure, Roster roster) : secure_(secure), roster_(std::move(roster)) {}

std::optional<dds::Guid> Senders::participant_of(const dds::ReaderBase& reader,
                                                 dds::InstanceHandle publication) {
  const auto it = writers_.find(publication);
  if (it != writers_.end()) return it->second;
  auto g = reader.writer_participant(publication);
  if (g) writers_.emplace(publication, *g);
  return g;
}

void Senders::learn(const dds::ReaderBase& reader) {
  for (const dds::InstanceHandle h : reader.matched_writers())
    if (!writers_.count(h)) participant_of(reader, h);
}

void Senders::note_announcers(const dds::ReaderBase& worker_reader) {
  announcers_.clear();
  for (const dds::InstanceHandle h : worker_reader.matched_writers())
    if (const auto g = participant_of(worker_reader, h)) announcers_.insert(*g);
  announcers_known_ = true;
}

bool Senders::departed(const std::string& worker_id) const {
  const auto it = workers_.find(worker_id);
  return announcers_known_ && it != workers_.end() && !announcers_.count(it->second.participant);
}

std::string Senders::host_of(const dds::Guid& p, const std::string& claimed) const {
  if (!secure_) return claimed;
  return dds::to_hex(p).substr(0, 12);  // the certificate's part of the GUID
}

bool Senders::revoked(const dds::Guid& p) const {
  const Roster::Entry* e = secure_ ? roster_.find(p) : nullptr;
  return e && e->revoked;
}

std::string Senders::describe(const dds::Guid& p) const {
  std::string s = "participant " + dds::to_hex(p);
  if (!secure_) return s + " (no DDS Security)";
  const Roster::Entry* e = roster_.find(p);
  if (!e) return s + " (certificate not in this coordinator's peers/)";
  return s + " (" + (e->revoked ? "revoked certificate " : "") + e->subject + ")";
}

std::optional<std::string> Senders::announce(const std::string& worker_id, const std::string& host,
                                             const dds::Guid& p) {
  if (revoked(p)) return describe(p) + " announced worker '" + worker_id + "'";
  auto it = workers_.find(worker_id);
  if (it == workers_.end()) {
    workers_[worker_id] = Binding{p, host_of(p, host), true};
    return std::nullopt;
  }
  Binding& b = it->second;
  if (b.participant == p) {
    b.live = true;
    return std::nullopt;
  }
  const bool holder_gone = announcers_known_ && !announcers_.count(b.participant);
  if (b.live && !(holder_gone && b.host == host_of(p, host)))
    return describe(p) + " announced worker '" + worker_id + "', which belongs to " +
           describe(b.participant);
  if (b.host != host_of(p, host))
    return describe(p) + " announced worker '" + worker_id + "' of another host (" +
           describe(b.participant) + ", departed)";
  b = Binding{p, host_of(p, host), true};
  return std::nullopt;
}

void Senders::gone(const std::string& worker_id) {
  auto it = workers_.find(worker_id);
  if (it != workers_.end()) it->second.live = false;
}

std::optional<std::string> Senders::check(const std::string& worker_id, const dds::Guid& p) const {
  if (revoked(p)) return "sent by " + describe(p);
  const auto it = workers_.find(worker_id);
  if (it == workers_.end())
    return "sent by " + describe(p) + " as worker '" + worker_id +
           "', which never announced itself on tomsweep/Worker";
  const Binding& b = it->second;
  if (b.participant == p) return std::nullopt;
  if (!b.live)
    for (const auto& [id, other] : workers_)
      if (other.live && other.participant == p && other.host == b.host) return std::nullopt;
  return "sent by " + describe(p) + ", not by worker '" + worker_id + "' (" +
         describe(b.participant) + ")";
}

std::optional<dds::Guid> Senders::participant(const std::string& worker_id) const {
  const auto it = workers_.find(worker_id);
  if (it == workers_.end()) return std::nullopt;
  return it->second.participant;
}

std::optional<dds::Guid> guid_from_hex(const std::string& hex) {
  if (hex.size() != 32) return std::nullopt;
  dds::Guid g{};
  for (size_t i = 0; i < g.size(); ++i) {
    unsigned v = 0;
    for (size_t k = 0; k < 2; ++k) {
      const char c = hex[2 * i + k];
      const int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
      if (d < 0) return std::nullopt;
      v = v * 16 + static_cast<unsigned>(d);
    }
    g[i] = static_cast<uint8_t>(v);
  }
  return g;
}

bool CampaignOwners::announce(const std::string& campaign, const std::string& coordinator,
                              int64_t started_unix_ms, const dds::Guid& p) {
  const Owner next{p, coordinator, started_unix_ms};
  auto it = owners_.find(campaign);
  if (it == owners_.end()) {
    owners_.emplace(campaign, next);
    return true;
  }
  Owner& o = it->second;
  if (o.participant == p) {
    o = next;
    return false;
  }
  // The owner's own ledger, restarted in another process.
  if (o.started_unix_ms == started_unix_ms) {
    o = next;
    return true;
  }
  return false;
}

std::map<std::string, CampaignOwners::Owner> CampaignOwners::keep_present(
    const std::set<dds::Guid>& present) {
  std::map<std::string, Owner> dropped;
  for (auto it = owners_.begin(); it != owners_.end();) {
    if (present.count(it->second.participant)) {
      ++it;
    } else {
      dropped.insert(*it);
      it = owners_.erase(it);
    }
  }
  return dropped;
}

CampaignOwners::Verdict CampaignOwners::judge(const std::string& campaign,
                                              const dds::Guid& p) const {
  const auto it = owners_.find(campaign);
  if (it == owners_.end()) return Verdict::kUnbound;
  return it->second.participant == p ? Verdict::kOwner : Verdict::kForeign;
}

const CampaignOwners::Owner* CampaignOwners::owner(const std::string& campaign) const {
  const auto it = owners_.find(campaign);
  return it == owners_.end() ? nullptr : &it->second;
}

}  // namespace tom::protocol
