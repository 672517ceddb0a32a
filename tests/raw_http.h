#pragma once
// Raw bytes to a daemon over loopback, and everything it says until it closes: for requests a
// client library would refuse to send (bad chunks, bytes that are not UTF-8, half a header).
#include <boost/asio.hpp>
#include <string>

namespace showroom::test {

inline std::string raw_exchange(uint16_t port, const std::string& bytes) {
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::socket s(ioc);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
  boost::asio::write(s, boost::asio::buffer(bytes));
  std::string reply;
  boost::system::error_code ec;
  char buf[4096];
  for (;;) {
    size_t n = s.read_some(boost::asio::buffer(buf), ec);
    if (ec) break;
    reply.append(buf, n);
  }
  return reply;
}

}  // namespace showroom::test
