#pragma once
// A blocking WebSocket client for /v1/stream (Boost.Beast), used by the tests and the benchmark,
// with a receive timeout so a caller fails instead of hanging when a message never comes.

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <map>
#include <string>

namespace showroom::client {

struct WsMessage {
  bool text = false;
  std::string data;
  nlohmann::json json() const { return nlohmann::json::parse(data); }
};

class WsClient {
 public:
  // receive_buffer > 0 shrinks the socket's receive buffer (a slow reader fills up sooner).
  // headers: more handshake headers (Authorization, Origin).
  WsClient(uint16_t port, const std::string& target, int timeout_ms = 60000, int receive_buffer = 0,
           std::map<std::string, std::string> headers = {})
      : ws_(ioc_), timeout_ms_(timeout_ms) {
    auto& sock = ws_.next_layer();
    sock.open(boost::asio::ip::tcp::v4());
    if (receive_buffer > 0) sock.set_option(boost::asio::socket_base::receive_buffer_size(receive_buffer));
    sock.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    // As browsers do for WebSockets: a small message right after another (a pick after a camera
    // message) is not held for the first one's delayed ACK (Nagle: 40 ms on Linux).
    sock.set_option(boost::asio::ip::tcp::no_delay(true));
    ws_.set_option(boost::beast::websocket::stream_base::decorator([headers](boost::beast::websocket::request_type& req) {
      for (auto& [name, value] : headers) req.set(name, value);
    }));
    ws_.handshake("127.0.0.1:" + std::to_string(port), target);
  }
  // The close frame's code and reason, once read() has thrown for a close.
  boost::beast::websocket::close_reason close_reason() const { return ws_.reason(); }
  void send(const nlohmann::json& j) { send_text(j.dump()); }
  void send_text(const std::string& s) {
    ws_.text(true);
    ws_.write(boost::asio::buffer(s));
  }
  void send_binary(const std::string& s) {
    ws_.binary(true);
    ws_.write(boost::asio::buffer(s));
  }
  // Throws boost::system::system_error on close, std::runtime_error on timeout.
  WsMessage read() {
    boost::beast::flat_buffer b;
    boost::system::error_code result = boost::asio::error::would_block;
    ws_.async_read(b, [&](boost::system::error_code ec, size_t) { result = ec; });
    ioc_.restart();
    ioc_.run_for(std::chrono::milliseconds(timeout_ms_));
    if (result == boost::asio::error::would_block) {
      ws_.next_layer().cancel();
      ioc_.restart();
      ioc_.run();
      throw std::runtime_error("no WebSocket message within " + std::to_string(timeout_ms_) + " ms");
    }
    if (result) throw boost::system::system_error(result);
    return {ws_.got_text(), boost::beast::buffers_to_string(b.data())};
  }
  // Reads until a text message of this type; binary messages in between are skipped.
  nlohmann::json read_type(const std::string& type) {
    for (;;) {
      auto m = read();
      if (m.text && m.json()["type"] == type) return m.json();
    }
  }
  // The next frame: its header and its image bytes.
  std::pair<nlohmann::json, std::string> read_frame() {
    auto head = read_type("frame");
    auto img = read();
    if (img.text) throw std::runtime_error("expected the frame's binary message, got " + img.data);
    return {head, img.data};
  }
  // The next frame that answers a change: one sample, not a refinement (a "samples" of 4, 16...)
  // of an earlier state that was on its way when the change was sent.
  std::pair<nlohmann::json, std::string> read_fresh_frame() {
    for (;;) {
      auto f = read_frame();
      if (f.first.value("samples", 1) <= 1) return f;
    }
  }
  void close() {
    boost::system::error_code ec;
    ws_.close(boost::beast::websocket::close_code::normal, ec);
  }

 private:
  boost::asio::io_context ioc_;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws_;
  int timeout_ms_;
};

}  // namespace showroom::client
