"""Tests of drivers.kobuki."""
