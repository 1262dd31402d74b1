
mod service;
