// /v1/stream: one WebSocket session per configurator page. Client messages change the session's
// state (camera, variant, material factors, output, size) or ask for a pick; the session renders
// the latest state whenever it is not already rendering or sending a frame. So:
//  - latest wins: messages that arrive while a frame is in flight are folded into the state and
//    the next frame shows all of them; intermediate states are never rendered;
//  - one frame in flight per client: the next render starts only after the previous frame's
//    bytes were handed to the socket, so a slow reader never makes the server buffer frames;
//  - fairness: each session keeps at most one job in the render queue, which is FIFO, so
//    sessions take turns on the GPU.
// Everything of a session runs on its connection's strand; no locks.
#include <boost/beast/websocket.hpp>

#include <cmath>
#include <deque>
#include <nlohmann/json.hpp>

#include "server_impl.h"

namespace showroom::server {

namespace websocket = beast::websocket;
using nlohmann::json;
using protocol::Problem;

namespace {

// {"type":"error",...}: the answer to a refused message or a failed job. seq is null when the
// message had none.
json error_message(std::optional<int64_t> seq, int status, const std::string& detail) {
  return {{"type", "error"}, {"seq", seq ? json(*seq) : json(nullptr)}, {"status", status}, {"detail", detail}};
}

class StreamSession : public std::enable_shared_from_this<StreamSession> {
 public:
  StreamSession(beast::tcp_stream stream, Server::Impl& server, StreamScene scene, protocol::RenderParams params)
      : ws_(std::move(stream)), server_(server), scene_(std::move(scene)), params_(std::move(params)) {
    // RenderParams::from_query already made a non-colour output EXR; colour frames keep the
    // format the URL asked for. The camera frames the bounds, as GET /v1/render does, until a
    // camera message.
    stream_format_ = params_.format;
    server_.streams++;
  }
  ~StreamSession() {
    server_.streams--;
    // Unpin on the render thread, where the store lives.
    Server::Impl* srv = &server_;
    std::string id = scene_.id;
    server_.queue->push([srv, id](Renderer&) {
      if (srv->service) srv->service->store().unpin(id);
    });
  }

  void run(Request req) {
    beast::get_lowest_layer(ws_).expires_never();  // the websocket's own timeouts take over
    websocket::stream_base::timeout t{};
    t.handshake_timeout = std::chrono::seconds(10);
    t.idle_timeout = server_.options.stream_idle_timeout;
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "showroomd"); }));
    ws_.read_message_max(64 * 1024);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->read();
      self->maybe_render();  // the first frame needs no message
    });
  }

 private:
  struct Outgoing {
    std::shared_ptr<const std::string> data;
    bool binary;
    bool ends_frame;  // the last message of a frame or pick: the next job may start
  };

  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {  // closed, timed out or broken: the session ends when its last handler returns
      closed_ = true;
      return;
    }
    bool text = ws_.got_text();
    std::string msg = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (!text) error(std::nullopt, 400, "binary messages are not understood; send JSON text");
    else handle(msg);
    read();
  }

  void error(std::optional<int64_t> seq, int status, const std::string& detail) {
    send_text(error_message(seq, status, detail).dump(), false);
  }

  // Applies one client message to the session state; errors leave the state as it was.
  void handle(const std::string& text) {
    json m;
    try {
      m = json::parse(text);
    } catch (const json::exception& e) {
      return error(std::nullopt, 400, std::string("not JSON: ") + e.what());
    }
    if (!m.is_object()) return error(std::nullopt, 400, "a message is a JSON object with a 'seq' and one change");
    if (!m.contains("seq") || !m["seq"].is_number_integer())
      return error(std::nullopt, 400, "a message needs an integer 'seq', increasing with every message");
    int64_t seq = m["seq"];
    if (seq <= received_seq_)
      return error(seq, 400, "seq " + std::to_string(seq) + " is not above the last one, " + std::to_string(received_seq_));
    received_seq_ = seq;  // a refused message still uses up its seq
    try {
      protocol::RenderParams next = params_;
      bool changes_frame = false;
      std::optional<std::pair<uint32_t, uint32_t>> pick;
      bool known = false;
      for (auto& [key, value] : m.items()) {
        if (key == "seq") continue;
        known = true;
        if (key == "camera") apply_camera(next, value), changes_frame = true;
        else if (key == "variant") apply_variant(next, value), changes_frame = true;
        else if (key == "material") apply_material(next, value), changes_frame = true;
        else if (key == "output") apply_output(next, value), changes_frame = true;
        else if (key == "size") apply_size(next, value), changes_frame = true;
        else if (key == "pick") pick = parse_pick(next, value);
        else throw protocol::bad_request("unknown message key '" + key + "'; known: camera, variant, material, output, size, pick");
      }
      if (!known) throw protocol::bad_request("the message changes nothing; give camera, variant, material, output, size or pick");
      seq_ = seq;
      params_ = std::move(next);
      if (changes_frame) dirty_ = true;
      if (pick) pick_ = Pick{seq, pick->first, pick->second};  // the newest pick replaces one not yet run
      maybe_render();
    } catch (const Problem& p) {
      error(seq, p.status, p.detail());
    } catch (const json::exception& e) {
      error(seq, 400, std::string("malformed message: ") + e.what());
    }
  }

  static std::array<float, 3> vec3(const json& v, const char* name) {
    if (!v.is_array() || v.size() != 3) throw protocol::bad_request(std::string("'") + name + "' must be [x, y, z]");
    std::array<float, 3> out{};
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()) || std::abs(v[i].get<double>()) > 1e30)
        throw protocol::bad_request(std::string("'") + name + "' must hold three finite numbers");
      out[i] = v[i].get<float>();
    }
    return out;
  }
  static double number(const json& o, const char* name, double lo, double hi) {
    if (!o.contains(name) || !o[name].is_number() || !std::isfinite(o[name].get<double>()) || o[name].get<double>() < lo ||
        o[name].get<double>() > hi)
      throw protocol::bad_request(std::string("'") + name + "' must be a number in [" + std::to_string(lo) + ", " +
                                  std::to_string(hi) + "]");
    return o[name].get<double>();
  }

  void apply_camera(protocol::RenderParams& p, const json& c) {
    if (!c.is_object()) throw protocol::bad_request("'camera' must be an object: {eye, target, up, yfov} or {orbit}");
    p.camera.reset();
    if (c.contains("orbit")) {
      // Around the centre of the scene's bounds: yaw about +Y from +Z, pitch up from the horizon.
      const json& o = c["orbit"];
      if (!o.is_object()) throw protocol::bad_request("'orbit' must be {yaw, pitch, distance}");
      double yaw = number(o, "yaw", -1e6, 1e6) * M_PI / 180.0;
      double pitch = std::clamp(number(o, "pitch", -90, 90), -89.9, 89.9) * M_PI / 180.0;
      double dist = number(o, "distance", 1e-6, 1e9);
      auto& ctr = scene_.center;
      p.eye = std::array<float, 3>{float(ctr[0] + dist * std::cos(pitch) * std::sin(yaw)), float(ctr[1] + dist * std::sin(pitch)),
                                   float(ctr[2] + dist * std::cos(pitch) * std::cos(yaw))};
      p.target = ctr;
      p.up = std::array<float, 3>{0, 1, 0};
    } else {
      if (!c.contains("eye") || !c.contains("target")) throw protocol::bad_request("'camera' needs eye and target, or orbit");
      p.eye = vec3(c["eye"], "eye");
      p.target = vec3(c["target"], "target");
      if (*p.eye == *p.target) throw protocol::bad_request("'eye' and 'target' are the same point");
      p.up = c.contains("up") ? vec3(c["up"], "up") : std::array<float, 3>{0, 1, 0};
      if ((*p.up)[0] == 0 && (*p.up)[1] == 0 && (*p.up)[2] == 0) throw protocol::bad_request("'up' must not be zero");
    }
    if (c.contains("yfov")) p.yfov_degrees = float(number(c, "yfov", 1e-3, 179.9));
  }

  void apply_variant(protocol::RenderParams& p, const json& v) {
    if (v.is_null() || (v.is_string() && v.get<std::string>().empty())) {
      p.variant.clear();  // back to the default materials
      return;
    }
    if (!v.is_string()) throw protocol::bad_request("'variant' must be a variant name (or null for the defaults)");
    std::string name = v;
    if (std::find(scene_.variants.begin(), scene_.variants.end(), name) == scene_.variants.end()) {
      std::string known;
      for (auto& n : scene_.variants) known += (known.empty() ? "" : ", ") + n;
      throw protocol::bad_request("the scene has no variant '" + name + "'; it has: " + (known.empty() ? "none" : known));
    }
    p.variant = name;
  }

  void apply_material(protocol::RenderParams& p, const json& m) {
    if (!m.is_object()) throw protocol::bad_request("'material' must be {name or index, and factors}");
    uint32_t index = 0;
    if (m.contains("index")) {
      if (!m["index"].is_number_integer() || m["index"].get<int64_t>() < 0 ||
          m["index"].get<int64_t>() >= int64_t(scene_.materials.size()))
        throw protocol::bad_request("material 'index' must be in [0, " + std::to_string(scene_.materials.size()) + ")");
      index = m["index"].get<uint32_t>();
    } else if (m.contains("name") && m["name"].is_string()) {
      auto it = std::find(scene_.materials.begin(), scene_.materials.end(), m["name"].get<std::string>());
      if (it == scene_.materials.end()) throw protocol::bad_request("no material is named '" + m["name"].get<std::string>() + "'");
      index = uint32_t(it - scene_.materials.begin());
    } else {
      throw protocol::bad_request("'material' needs a 'name' or an 'index'");
    }
    auto o = protocol::MaterialOverride::from_json(m, index);
    // Merge with earlier overrides of the same material.
    for (auto& old : p.materials) {
      if (old.material != index) continue;
      if (!o.base_color) o.base_color = old.base_color;
      if (!o.metallic) o.metallic = old.metallic;
      if (!o.roughness) o.roughness = old.roughness;
      if (!o.emissive) o.emissive = old.emissive;
    }
    std::erase_if(p.materials, [&](auto& x) { return x.material == index; });
    p.materials.push_back(o);
  }

  void apply_output(protocol::RenderParams& p, const json& v) {
    std::string list;
    if (v.is_string()) list = v;
    else if (v.is_array())
      for (auto& x : v) list += (list.empty() ? "" : ",") + (x.is_string() ? x.get<std::string>() : std::string("?"));
    else throw protocol::bad_request("'output' must be an output name or a list of them");
    auto parsed = protocol::RenderParams::from_query({{"output", list}}, server_.options.limits);
    p.outputs = parsed.outputs;
    p.format = p.color_only() ? stream_format_ : protocol::ImageFormat::exr;
  }

  void apply_size(protocol::RenderParams& p, const json& v) {
    if (!v.is_object()) throw protocol::bad_request("'size' must be {width, height}");
    auto& lim = server_.options.limits;
    p.width = int(number(v, "width", 1, lim.max_width));
    p.height = int(number(v, "height", 1, lim.max_height));
    if (v["width"].get<double>() != std::floor(v["width"].get<double>()) ||
        v["height"].get<double>() != std::floor(v["height"].get<double>()))
      throw protocol::bad_request("'size' width and height are whole pixels");
  }

  std::pair<uint32_t, uint32_t> parse_pick(const protocol::RenderParams& p, const json& v) {
    if (!v.is_object()) throw protocol::bad_request("'pick' must be {x, y} in pixels");
    double x = number(v, "x", 0, p.width - 1e-9), y = number(v, "y", 0, p.height - 1e-9);
    return {uint32_t(x), uint32_t(y)};
  }

  // Starts the next job when nothing is in flight: a pick first (it is cheap and someone waits
  // on it), else a frame when the state changed since the last one.
  void maybe_render() {
    if (closed_ || in_flight_) return;
    auto self = shared_from_this();
    auto exec = ws_.get_executor();
    Server::Impl* srv = &server_;
    protocol::RenderParams params = params_;
    params.scene = scene_.id;
    if (pick_) {
      Pick pk = *pick_;
      pick_.reset();
      in_flight_ = true;
      bool queued = server_.queue->push([self, exec, srv, params, pk](Renderer& r) {
        json j;
        try {
          PickResult hit = srv->service->pick(r, params, pk.x, pk.y);
          j = {{"type", "pick"}, {"seq", pk.seq}, {"x", pk.x}, {"y", pk.y}};
          j["node"] = hit.node ? json(*hit.node) : json(nullptr);
          j["name"] = hit.node ? json(hit.node_name) : json(nullptr);
          j["material"] = hit.material ? json(*hit.material) : json(nullptr);
          j["material_name"] = hit.material ? json(hit.material_name) : json(nullptr);
          j["position"] = hit.position ? json(*hit.position) : json(nullptr);
        } catch (const Problem& p) {
          j = error_message(pk.seq, p.status, p.detail());
        } catch (const std::exception& e) {
          j = error_message(pk.seq, 500, e.what());
        }
        net::post(exec, [self, text = j.dump()] { self->send_text(text, true); });
      });
      if (!queued) in_flight_ = false;
      return;
    }
    if (!dirty_) return;
    dirty_ = false;
    in_flight_ = true;
    int64_t seq = seq_;
    bool queued = server_.queue->push([self, exec, srv, params, seq](Renderer& r) {
      json head;
      std::shared_ptr<std::string> image;
      try {
        RenderReply reply = srv->service->render(r, SceneBody{}, params);
        srv->renders++;
        json passes = json::array();
        for (auto& p : reply.passes) passes.push_back({{"name", p.name}, {"ms", p.gpu_ms}});
        head = {{"type", "frame"},         {"seq", seq},
                {"width", params.width},   {"height", params.height},
                {"format", protocol::to_string(params.format)},
                {"content_type", reply.content_type},
                {"passes", passes},        {"render_ms", reply.render_ms},
                {"encode_ms", reply.encode_ms}, {"upload_ms", reply.upload_ms},
                {"bytes", reply.body.size()}};
        image = std::make_shared<std::string>(reply.body.begin(), reply.body.end());
      } catch (const Problem& p) {
        head = error_message(seq, p.status, p.detail());
      } catch (const std::exception& e) {
        head = error_message(seq, 500, e.what());
      }
      net::post(exec, [self, text = head.dump(), image] {
        self->send_text(text, !image);
        if (image) self->enqueue({image, true, true});
      });
    });
    if (!queued) in_flight_ = false;
  }

  void send_text(const std::string& text, bool ends_frame) {
    enqueue({std::make_shared<const std::string>(text), false, ends_frame});
  }

  void enqueue(Outgoing o) {
    if (closed_) return;
    // Frames are bounded by in_flight_; only error replies can pile up, from a client that
    // sends bad messages faster than it reads. Beyond this it is closed.
    if (writes_.size() >= 256) {
      closed_ = true;
      beast::get_lowest_layer(ws_).close();
      return;
    }
    writes_.push_back(std::move(o));
    size_t n = writes_.size(), seen = server_.stream_pending_max.load();
    while (n > seen && !server_.stream_pending_max.compare_exchange_weak(seen, n)) {
    }
    if (!writing_) write_next();
  }

  void write_next() {
    if (writes_.empty() || closed_) {
      writing_ = false;
      return;
    }
    writing_ = true;
    Outgoing& o = writes_.front();
    ws_.binary(o.binary);
    ws_.async_write(net::buffer(*o.data), [self = shared_from_this()](beast::error_code ec, size_t) {
      Outgoing done = std::move(self->writes_.front());
      self->writes_.pop_front();
      if (ec) {
        self->closed_ = true;
        self->writing_ = false;
        return;
      }
      if (done.ends_frame) {
        self->in_flight_ = false;
        self->maybe_render();
      }
      self->write_next();
    });
  }

  struct Pick {
    int64_t seq;
    uint32_t x, y;
  };

  websocket::stream<beast::tcp_stream> ws_;
  Server::Impl& server_;
  StreamScene scene_;
  protocol::RenderParams params_;
  protocol::ImageFormat stream_format_;
  beast::flat_buffer buffer_;
  int64_t seq_ = 0;           // the latest message applied: what frames report
  int64_t received_seq_ = 0;  // the latest message received
  bool dirty_ = true;  // the state changed since the last frame began
  bool in_flight_ = false;
  bool closed_ = false;
  bool writing_ = false;
  std::optional<Pick> pick_;
  std::deque<Outgoing> writes_;
};

}  // namespace

void start_stream_session(beast::tcp_stream stream, Request req, Server::Impl& server, StreamScene scene,
                          protocol::RenderParams params) {
  std::make_shared<StreamSession>(std::move(stream), server, std::move(scene), std::move(params))->run(std::move(req));
}

}  // namespace showroom::server
