mu
