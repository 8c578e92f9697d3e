# MovWriter throughput and PNG extraction vs the ffmpeg CLI (docs/container.md).
serdp_add_bench(NAME videoencoder SRCS main.cpp LIBS serdp::videoencoder serdp::core spdlog::spdlog)
