# Writes a C++ file that returns the bytes of IN as a std::string from function FN.
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" len)
math(EXPR bytes "${len} / 2")
string(REGEX REPLACE "(..)" "0x\\1," arr "${hex}")
file(WRITE ${OUT} "#include <string>\nnamespace showroom {\nstatic const unsigned char k_data[${bytes} + 1] = {${arr} 0};\nconst std::string& ${FN}() {\n  static const std::string s(reinterpret_cast<const char*>(k_data), ${bytes});\n  return s;\n}\n}\n")
